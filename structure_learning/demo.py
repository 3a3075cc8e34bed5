"""`python -m structure_learning.demo` (`make demo`): the command of `structure_learning.reporting.demo`."""

from structure_learning.reporting.demo import main

if __name__ == "__main__":
    raise SystemExit(main())

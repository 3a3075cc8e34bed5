"""`python -m structure_learning.evaluate`: the command of `structure_learning.reporting.robustness`."""

from structure_learning.reporting.robustness import main

if __name__ == "__main__":
    raise SystemExit(main())

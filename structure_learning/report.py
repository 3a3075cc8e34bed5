"""`python -m structure_learning.report`: the command of `structure_learning.reporting.report`."""

from structure_learning.reporting.report import main

if __name__ == "__main__":
    raise SystemExit(main())

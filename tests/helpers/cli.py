"""Run the `structure-learning` console script in-process and check its one-line errors."""

from structure_learning.inference.cli import main


def run(argv, capsys):
    """(exit code, stdout, stderr) of the console script's main()."""
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as e:  # argparse usage errors
        rc = e.code
    out, err = capsys.readouterr()
    return rc, out, err


def assert_one_line_error(rc, err, words):
    assert rc == 2
    assert err.endswith("\n") and err.count("\n") == 1, err
    assert "Traceback" not in err
    assert words in err, err

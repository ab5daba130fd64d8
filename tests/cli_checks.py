"""A check shared by the command-line tests: a one-line error, exit 2, nothing written."""

from activeseat.cli import main


def expect_bad(capsys, argv, out, fragment):
    """``activeseat argv`` fails with exit 2 and one ``activeseat: error:`` line holding
    ``fragment``, and ``out`` is not written."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("activeseat: error:") and "\n" not in err
    assert fragment in err
    assert not out.exists()

"""The one exception type for bad user input, shared by every layer of the workbench."""


class InputError(ValueError):
    """Bad input from a user: a file, a column, a setting or a name.

    The message is one line that says what is wrong and where (file, column, setting), so that
    the command line can print it as it is and exit with code 2.
    """

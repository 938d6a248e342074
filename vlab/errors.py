"""Exceptions that vlab raises for problems the user can fix.

Every message names the offending value, its unit and what would be accepted.
The command line turns an :class:`InputError` into one line on stderr and exit
status 2.
"""


class InputError(ValueError):
    """A bad value given by the user (a file, a parameter, an option).

    The message is meant to be shown as it is: one line naming the value, its
    unit and what is allowed.
    """

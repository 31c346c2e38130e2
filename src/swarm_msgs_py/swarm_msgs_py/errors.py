"""Errors of the swarm contract."""


class MessageError(ValueError):
    """A message that breaks the contract: malformed bytes, wrong frame, non-finite values.

    The text is one readable line naming the topic or field at fault.
    """

"""Errors of the bag tools; messages name the bag, file, topic or type at fault."""

__all__ = ['BagError', 'BagFormatError', 'TypeNotFoundError']


class BagError(Exception):
    """Base class of every bag-tool error."""


class BagFormatError(BagError):
    """A bag directory, metadata file or MCAP file is missing, malformed or inconsistent."""


class TypeNotFoundError(BagError):
    """A message type has no definition or type description on this machine."""

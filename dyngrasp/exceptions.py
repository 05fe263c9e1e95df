"""Exceptions raised by dyngrasp. Each message says what went wrong and what to do."""


class DyngraspError(Exception):
    """Base class of every dyngrasp error."""


class ConfigError(DyngraspError):
    """A config file or value is invalid; the message names the file and the field."""


class InvalidTargetError(DyngraspError):
    """A motion target was refused (non-finite or malformed); the arm keeps holding."""


class IKError(DyngraspError):
    """Inverse kinematics was asked something it cannot answer (bad shapes, unknown frame)."""


class PerceptionInputError(DyngraspError):
    """An RGB-D frame or point cloud is empty or malformed; the message says which part."""


class MessageError(DyngraspError):
    """A wire message is malformed, truncated, of another version or not finite; it is dropped."""


class CheckpointError(DyngraspError):
    """Network weights are missing, truncated, of another version or another network; the
    message names the file and the version expected."""

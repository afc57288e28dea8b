"""The one exception type of object_models."""


class ObjectError(ValueError):
    """An object id, source file or mesh is unusable; the message names which and why."""

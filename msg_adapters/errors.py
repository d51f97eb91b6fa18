"""The one error type of the adapters: a message that cannot be turned into core types."""


class AdapterError(ValueError):
    """A ROS message is malformed, non-finite or in an unexpected frame.

    The message text says what is wrong (``"ego odometry: frame 'odom' is not the road
    frame 'map'"``); nodes log it (throttled) and fall back, they never crash on it.
    """

"""Music to Dance: a Blender extension that makes an avatar dance to a song."""

from .dance_addon import register, unregister  # noqa: F401

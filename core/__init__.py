"""Music to Dance core: pure Python (numpy; torch only for training), no bpy."""

__version__ = "0.1.0"

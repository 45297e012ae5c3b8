"""GVS statics of rod-driven soft continuum robots (ROS-free core)."""

__version__ = '0.1.0'

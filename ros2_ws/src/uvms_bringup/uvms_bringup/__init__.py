"""uvms_bringup."""

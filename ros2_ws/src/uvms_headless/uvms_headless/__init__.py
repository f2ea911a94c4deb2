"""uvms_headless."""

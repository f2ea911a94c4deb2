"""uvms_sim."""

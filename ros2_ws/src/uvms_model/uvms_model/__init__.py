"""uvms_model."""

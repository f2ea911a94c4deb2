"""uvms_cbf_control."""

"""uvms_campaign."""

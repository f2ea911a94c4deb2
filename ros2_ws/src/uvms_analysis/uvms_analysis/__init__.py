"""uvms_analysis."""

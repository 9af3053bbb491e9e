"""The lit, normal-mapped preview."""

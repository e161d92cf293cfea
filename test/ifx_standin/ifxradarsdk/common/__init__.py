"""Stand-in of ``ifxradarsdk.common``."""

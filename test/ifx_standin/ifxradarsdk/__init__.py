"""Stand-in of Infineon's ``ifxradarsdk`` package (tests only; see ../README.md)."""


def get_version_full() -> str:
    return '3.5.0+standin'

# ruff: noqa: N999 -- the package name is the SDK's
"""Stand-in of Infineon's older ``ifxAvian`` package (tests only; see ../README.md)."""

"""Dataset preparers, one module each, registered by the name ``clpr prepare NAME`` takes."""

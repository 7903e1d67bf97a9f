"""File-system helpers: atomic writes and staging folders (the only place clpr renames files)."""

"""Reports of finished runs: tables (console, Markdown, CSV), heat-maps and curves (PNG), HTML."""

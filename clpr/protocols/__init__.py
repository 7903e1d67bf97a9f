"""Built-in continual protocols (YAML files under clpr/resources/protocols)."""

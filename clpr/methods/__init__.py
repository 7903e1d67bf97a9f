"""Continual-learning methods, one file each (``@register("methods", NAME)``)."""

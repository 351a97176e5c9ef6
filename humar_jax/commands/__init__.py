"""One module per ``humar`` sub-command; each exposes ``register(parser)`` which sets ``func``."""

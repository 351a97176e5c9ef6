"""HUMAR-S: the synthetic continuous-action dataset generator."""

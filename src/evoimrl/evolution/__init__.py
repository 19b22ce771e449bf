"""The genetic algorithm over the reinforcer weights (Sec. III-D)."""

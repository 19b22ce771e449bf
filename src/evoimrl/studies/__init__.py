"""Studies: conditions x seeds from one declarative file, with their statistics."""

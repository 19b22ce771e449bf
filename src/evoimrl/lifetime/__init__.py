"""One robot's life: childhood, adulthood and fitness (Sec. III-C, III-D)."""

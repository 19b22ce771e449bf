"""The learners: experts (reinforcer, actor, evaluator) and the selector (Sec. III-C)."""

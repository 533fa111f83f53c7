"""Model assembly: a validated scenario -> the plain arrays and records a kernel runs on (one module per model)."""

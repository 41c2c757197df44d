"""Small helpers shared across tgdt."""

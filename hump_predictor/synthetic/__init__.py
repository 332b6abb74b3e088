"""A synthetic yard with a hidden truth: event streams (generator) and recorded days (days)."""

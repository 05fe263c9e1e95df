"""Synthetic training data for the learned modules."""

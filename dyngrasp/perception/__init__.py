"""Grasp perception behind one interface (see base.py)."""

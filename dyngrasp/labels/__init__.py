"""Analytic grasp labels: what the geometry module learns from and what evaluation judges by."""

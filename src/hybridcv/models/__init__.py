"""Hybrid CV and classical network models, and their parameter counts."""

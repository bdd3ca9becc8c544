"""Backends that read a :class:`solver.curve.Curve`; families never know they exist."""

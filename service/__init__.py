"""kcurve HTTP service: the adapter between HTTP and :mod:`solver` (no math here)."""

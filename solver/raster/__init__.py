"""Raster sketches to curves: binarize, trace outlines and centrelines, salient points, fit.

The entry point is :func:`solver.raster.pipeline.vectorize`.
"""

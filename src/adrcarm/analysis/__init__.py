"""Frequency-domain analysis of the joint loops: linear models, measured responses, margins, tuning.

See docs/analysis.md.
"""

"""Evaluation: tracking metrics (GOSPA, OSPA, track statistics) and the Autoferry runner."""

from seawatch.eval.metrics import GospaResult, TrackScorer, gospa, ospa

__all__ = ["GospaResult", "TrackScorer", "gospa", "ospa"]

"""The blind benchmark's truth: independent simulators (two families: the ring, and the ring
with a deep tread layer), their cases and the scorer.

Nothing in ``tire_enveloping.diagnose`` (or anything it imports) may import this package:
the benchmark calls the diagnosis, never the other way round.
"""

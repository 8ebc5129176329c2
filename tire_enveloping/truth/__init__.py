"""The blind benchmark's truth: an independent ring simulator, its cases and the scorer.

Nothing in ``tire_enveloping.diagnose`` (or anything it imports) may import this package:
the benchmark calls the diagnosis, never the other way round.
"""

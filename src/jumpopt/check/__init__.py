"""Verdicts on a solved jump: verification (replay, fine resample, energy, tracked flight), metrics, the
tracking check (nominal and mismatched robots) and the trust levels. Imports: jump, sim and below.
(Nothing is re-exported here: the function ``verify`` would shadow its module; ``from jumpopt import
verify`` is the front door.)
"""

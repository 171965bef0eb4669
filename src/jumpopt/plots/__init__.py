"""Figures (matplotlib, no backend chosen here). Imports: check, jump, robot and below.
"""

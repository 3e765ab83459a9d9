"""Validating force models: repeated random splits (§3.7, §4.5.1.2) in :mod:`.validation`."""

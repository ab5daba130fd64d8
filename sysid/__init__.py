"""Seat measurements, spectra and primary/secondary path identification."""

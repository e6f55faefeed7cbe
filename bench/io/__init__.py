"""Readers for dataset and results files in their standard on-disk formats."""

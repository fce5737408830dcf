"""Generators of the pages' numbers, called from conf.py when the docs are built."""

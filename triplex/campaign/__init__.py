"""Fault-injection campaigns from YAML."""

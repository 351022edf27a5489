"""Configuration: YAML files -> validated frozen dataclasses (profiles, vehicles, rates)."""

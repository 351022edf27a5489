"""Packaged data: DBC files (repository ``dbc/``) and bundled traces (repository ``fixtures/``)."""

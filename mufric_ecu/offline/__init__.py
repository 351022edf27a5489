"""Offline work behind the CLI: evaluation against simulated truth, training, identification, the
real-log regression, trace <-> table conversion."""

"""Runtime: the cycle, the offline replay, the rate keeper and the live service."""

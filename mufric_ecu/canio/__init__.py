"""Bytes in and out: the frame buffer, the bus link and candump traces."""

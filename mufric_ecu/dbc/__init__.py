"""DBC handling: cantools at load time, flat layout tables, njit decode/encode, E2E and message health."""

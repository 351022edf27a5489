"""Pure njit kernels: arrays in, arrays out, no I/O, no clock.

Named ``<algo>_<verb>``; outputs go into arrays passed last; tunables are arguments.
Per-element helpers take scalars only: an njit function that takes arrays pays an
NRT incref/decref per array and call (measured in the codec: about 5x the helper's
own cost). Equations cite the papers of docs/references.md by number.
"""

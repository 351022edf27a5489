"""``mufric-ecu monitor``: a live view of the mufric output frames on a bus (model.py: frames -> state;
view.py: the terminal view, rich where installed, plain lines otherwise)."""

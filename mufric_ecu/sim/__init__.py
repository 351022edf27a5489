"""Vehicle simulator with ground truth: the project's open stand-in for veDYNA (Song 2017).

Data flow: scenario YAML (``scenario``) -> driver inputs and road friction tables (``driver``, ``road``)
-> one njit loop of the full-vehicle plant (``plant``, tires in ``tire``) -> true sensor signals and truth
-> sensor models (``sensors``) -> frames through the project's DBC codec (``trace``) and ``.truth.npz``
(``truth``). ``run.simulate`` ties them together; ``mufric-ecu sim`` is its command line.
"""

SIM_VERSION = "1"

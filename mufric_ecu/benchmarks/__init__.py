"""The timing benchmark's sections (``mufric-ecu bench``), the allocation check, the latency measurement
and the estimator step's C port."""

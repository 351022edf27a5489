# Data package: installed as mufric_ecu.data.dbc (see pyproject.toml).

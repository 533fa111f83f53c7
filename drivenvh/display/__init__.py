"""How results are shown to a person: display units and number formatting (:mod:`.values`) and
terminal tables that fit the width (:mod:`.tables`).

Imports nothing of drivenvh but :mod:`drivenvh.units`, and no numpy: ``drivenvh show`` and
``validate`` use it too.
"""

SYSTEMS = ("display", "si")
"""The unit systems of printed tables and CSV files (the CLI's ``--units``): display units or SI."""

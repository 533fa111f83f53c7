"""The contact-law registry of gear meshes: scenario name -> integer code the kernels switch on.

No numpy: the scenario schema and the solvers read the same table.
"""

from __future__ import annotations

CONTACT_LAWS: dict[str, int] = {
    "kelvin_voigt": 0,   # spring and damper over the contact region (piecewise linear)
    "non_pulling": 1,    # the same, force clipped at zero (the damper cannot pull the teeth together)
}
LAW_KELVIN_VOIGT = CONTACT_LAWS["kelvin_voigt"]
LAW_NON_PULLING = CONTACT_LAWS["non_pulling"]
CONTACT_LAW_NAMES = tuple(CONTACT_LAWS)

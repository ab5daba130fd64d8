"""Physical constants shared by every layer (one value each)."""

GRAVITY_M_S2 = 9.80665  # standard acceleration of gravity (ISO 80000-3), m/s^2

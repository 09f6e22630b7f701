"""Node kinds shared by the kernels and the assembly that fills their arrays."""

FREE = 0  # integrated: a = F / m
FIXED = 1  # never moves (the fixing point, a support)
HELD = 2  # fixed until the release rule frees it (Section 3.3.2), then FREE
ATTACHED = 3  # the tow point P, rigidly carried by the rocket (eq. 10)
STOWED = 4  # waiting in the container at its mouth until the paid-out line reaches it, then FREE

NAMES = {FREE: "free", FIXED: "fixed", HELD: "held", ATTACHED: "attached", STOWED: "stowed"}

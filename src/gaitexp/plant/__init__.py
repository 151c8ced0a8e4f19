"""Plants: what the controller drives (``none`` = open loop, the recorded joint angles)."""

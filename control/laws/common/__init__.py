"""What the control laws share: the secondary and primary paths, the rotor reference (tachometer),
the sampled controller every law derives from, the command's limits and the error gain schedule."""

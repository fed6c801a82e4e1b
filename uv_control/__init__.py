"""The PD position-path regulator and thruster mixing (paper section III.A)."""

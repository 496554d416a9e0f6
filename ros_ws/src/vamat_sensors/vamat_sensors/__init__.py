"""The simulated sensing world of vamat."""

"""What every vamat package shares and no simulator is needed for: conversions, geometry, bags, nodes."""

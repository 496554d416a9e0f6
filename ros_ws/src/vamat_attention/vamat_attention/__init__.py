"""The visual attention model and sampling strategies of vamat."""

"""What follows the colony: ``shortcut``, the line-of-sight shortcut of a path."""

# Camera drivers and recorded sequences (see the drivers issue).

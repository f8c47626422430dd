"""PyTorch reference of the EmbodiedScan detection inference path (the parity oracle)."""

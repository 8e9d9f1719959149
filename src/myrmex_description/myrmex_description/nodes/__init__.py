"""The nodes of myrmex_description."""

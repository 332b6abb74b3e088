"""Topics, QoS, message mappings and stamp conversion: written once (being filled in)."""

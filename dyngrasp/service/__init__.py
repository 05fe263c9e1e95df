"""The Zenoh service: wire messages (this package grows nodes, key expressions and clients)."""

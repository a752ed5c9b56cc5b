"""Live view of a running flexjoint demo in Foxglove (WebSocket server, 3D scene, layout)."""

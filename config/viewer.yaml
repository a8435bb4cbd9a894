# ros__parameters of the viewer node (Foxglove WebSocket server on the suite's topics).
/**:
  ros__parameters:
    host: 127.0.0.1            # 0.0.0.0 = every interface (no login: trusted networks only)
    port: 8765                 # 0 = any free port

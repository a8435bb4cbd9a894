# ros__parameters of the recorder node.
/**:
  ros__parameters:
    output: ""                 # "" = bha_<date>_<time> in the working directory
    topics: [""]               # [""] = every topic under the namespace
    chunk_duration: 0.5        # s: at most this much is lost if the recorder is killed
    discovery_period: 0.5      # s
    compression: none          # none | zstd | lz4

# rosdep keys bha_ros needs that rosdistro's own lists do not define (pip packages, pinned
# versions in requirements.txt). Register once, then `rosdep update`:
#   echo "yaml file://$PWD/rosdep/bha_ros.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/50-bha_ros.list
python3-mcap-pip:
  debian:
    pip:
      packages: [mcap]
  ubuntu:
    pip:
      packages: [mcap]
python3-mcap-ros2-support-pip:
  debian:
    pip:
      packages: [mcap-ros2-support]
  ubuntu:
    pip:
      packages: [mcap-ros2-support]
python3-lz4-pip:
  debian:
    pip:
      packages: [lz4]
  ubuntu:
    pip:
      packages: [lz4]
python3-zstandard-pip:
  debian:
    pip:
      packages: [zstandard]
  ubuntu:
    pip:
      packages: [zstandard]
python3-foxglove-sdk-pip:
  debian:
    pip:
      packages: [foxglove-sdk]
  ubuntu:
    pip:
      packages: [foxglove-sdk]
python3-websockets-pip:
  debian:
    pip:
      packages: [websockets]
  ubuntu:
    pip:
      packages: [websockets]
python3-gymnasium-pip:
  debian:
    pip:
      packages: [gymnasium]
  ubuntu:
    pip:
      packages: [gymnasium]

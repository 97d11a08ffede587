# rosdep keys for the Python libraries that rosdistro's rosdep/python.yaml does not define.
# Use: echo "yaml file://$PWD/rosdep.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/50-gargaml.list
#      rosdep update && rosdep install --from-paths src --ignore-src -y
# Versions are pinned in requirements.txt (the one place); rosdep installs the latest.
python3-mcap-pip:
  '*':
    pip:
      packages: [mcap]
python3-rliable-pip:
  '*':
    pip:
      packages: [rliable]
python3-imageio-ffmpeg-pip:
  '*':
    pip:
      packages: [imageio-ffmpeg]
python3-ray-pip:
  '*':
    pip:
      packages: ['ray[client]']

# rosdep rules for the keys of rdsr_model that rosdistro does not define (pip-only packages).
# Add them once:  echo "yaml file://$PWD/rosdep/rdsr_model.yaml" |
#   sudo tee /etc/ros/rosdep/sources.list.d/50-rdsr_model.list && rosdep update
python3-rosbags-pip:
  debian:
    pip:
      packages: [rosbags]
  fedora:
    pip:
      packages: [rosbags]
  osx:
    pip:
      packages: [rosbags]
  ubuntu:
    pip:
      packages: [rosbags]
python3-dask-pip:
  debian:
    pip:
      packages: [dask, distributed]
  fedora:
    pip:
      packages: [dask, distributed]
  osx:
    pip:
      packages: [dask, distributed]
  ubuntu:
    pip:
      packages: [dask, distributed]

# The imuchar environment for conda users. It must agree with requirements.lock
# (the pins below are the lock's; tests/test_environment.py checks that they match).
#   conda env create -f environment.yml && conda activate imuchar
name: imuchar
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - jupyterlab=4.6.7
  - numpy=2.4.6
  - scipy=1.17.1
  - pandas=3.1.2
  - matplotlib=3.11.2
  - allantools=2024.6
  - papermill=2.7.0
  - nbconvert=7.18.0
  - ipykernel=7.4.0
  - pyarrow=26.0.1
  - numba=0.68.1
  - dask=2026.8.0
  - distributed=2026.8.0
  - jsonschema=4.26.0
  - pyyaml=6.0.4
  - rosbags=0.11.9
  - pyulog=1.3.0
  - pytest=9.2.0
  - pytest-xdist=3.8.0
  - ruff=0.17.5
  - hypothesis=6.170.40
  - pip:
      - allan-variance==1.0  # the peer estimator of the tests and make validate (PyPI only)
      - -e .

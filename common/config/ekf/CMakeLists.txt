# parallax::ekf_config — the EKF's options from protobuf text (idl/ekf.proto, EkfConfig) ↔
# parallax::ekf::EkfOptions. Apart from parallax::config so that config (and dataset through
# it) does not depend on the EKF.
parallax_library(ekf_config
  SOURCES src/ekf_config.cpp
  PUBLIC_LINKS parallax::ekf parallax::config)

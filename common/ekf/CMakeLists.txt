# parallax::ekf — the inverse-depth EKF itself (Civera/Davison/Montiel): state, models, every
# covariance operation (StateHelper), the second-view measurement. No image processing: the
# tracker around it (MonoSlam) is parallax::slam.
file(GLOB _ekf_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
parallax_library(ekf
  SOURCES ${_ekf_sources}
  PUBLIC_LINKS parallax::geometry parallax::types parallax::base)

# The agents' transport-free parts (agents/common): the initializer service on synthetic pairs.
parallax_gtest(agents SOURCES test_initializer_service.cpp test_known_points.cpp test_marker_human.cpp
               LINKS parallax::agent parallax::sim parallax::config parallax::test_support opencv_imgproc)
target_include_directories(test_agents PRIVATE ${PARALLAX_SOURCE_DIR}/tests/coop)
parallax_gcc_pr106247_workaround(test_initializer_service.cpp)

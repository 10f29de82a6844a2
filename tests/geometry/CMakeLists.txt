parallax_gtest(geometry SOURCES test_so3_se3.cpp test_camera.cpp LINKS parallax::geometry parallax::test_support)

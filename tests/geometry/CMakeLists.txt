parallax_gtest(geometry SOURCES test_so3_se3.cpp test_camera.cpp test_rounding.cpp LINKS parallax::geometry parallax::test_support)
# GCC 12 false -Warray-bounds (PR 106247) with AVX: Eigen comma initialiser of Vec3s (test_so3_se3.cpp).
parallax_gcc_pr106247_workaround(test_so3_se3.cpp)

parallax_gtest(eval SOURCES test_trajectory.cpp test_map_match.cpp LINKS parallax::eval)

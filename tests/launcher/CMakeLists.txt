parallax_gtest(launcher SOURCES test_launcher.cpp LINKS parallax_launcher parallax::config)

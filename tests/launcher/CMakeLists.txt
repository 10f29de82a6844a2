parallax_gtest(launcher SOURCES test_launcher.cpp test_agent_config.cpp LINKS parallax_launcher parallax::config parallax::agent parallax::test_support)

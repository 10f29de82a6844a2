parallax_gtest(base SOURCES test_printf.cpp test_out_file.cpp LINKS parallax::base parallax::test_support)

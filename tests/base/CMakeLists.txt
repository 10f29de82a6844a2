parallax_gtest(base SOURCES test_printf.cpp LINKS parallax::base)

parallax_library(base
  SOURCES src/log.cpp src/printf.cpp
  PUBLIC_LINKS spdlog::spdlog)

parallax_library(base
  SOURCES src/log.cpp
  PUBLIC_LINKS spdlog::spdlog)

parallax_library(base
  SOURCES src/log.cpp src/out_file.cpp src/printf.cpp
  PUBLIC_LINKS spdlog::spdlog)

# parallax::bag — recordings of DDS samples in an SQLite file with the layout of ROS 2
# rosbag2's sqlite3 storage (schema version 3), so bag tools can open it (docs/formats.md,
# "Recordings"). No DDS here: it stores and returns serialized samples.
parallax_library(bag
  SOURCES src/bag.cpp
  PUBLIC_LINKS parallax::base
  PRIVATE_LINKS SQLite::SQLite3)

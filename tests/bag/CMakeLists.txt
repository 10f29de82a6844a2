# parallax::bag: recordings written, read back, refused when they are not one, and whole after
# the recorder is killed.
parallax_gtest(bag SOURCES test_bag.cpp LINKS parallax::bag SQLite::SQLite3)

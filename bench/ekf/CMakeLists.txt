parallax_benchmark(bench_ekf SOURCES bench_ekf.cpp LINKS parallax::slam parallax::sim)

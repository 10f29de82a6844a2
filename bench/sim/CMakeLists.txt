parallax_benchmark(bench_sim SOURCES bench_render.cpp LINKS parallax::sim)

# A project of one's own that uses an installed bvhforge:
#   cmake -S examples/consumer -B build-consumer -DCMAKE_PREFIX_PATH=<bvhforge's install prefix>
#   cmake --build build-consumer && build-consumer/consumer
cmake_minimum_required(VERSION 3.24)
project(bvhforge_consumer LANGUAGES CXX)

find_package(bvhforge 0.2 CONFIG REQUIRED)

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE bvhforge::bvhforge)

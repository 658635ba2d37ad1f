# A project of someone else's: finds an installed posefair and links both of its libraries.
cmake_minimum_required(VERSION 3.25)
project(posefair_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(posefair CONFIG REQUIRED)
add_executable(consumer consumer.cc)
target_link_libraries(consumer PRIVATE posefair::core posefair::client)

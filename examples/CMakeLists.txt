# A robot's own program using the installed embeddable library (libembodied-perceptron-dev).
#
#   cmake -S examples -B build-example -DCMAKE_PREFIX_PATH=<the install prefix>   (none for /usr)
#   cmake --build build-example
#   build-example/detect_box_room MODEL.epm
#
# Without CMake, pkg-config gives the same (PKG_CONFIG_PATH=<prefix>/lib/<multiarch>/pkgconfig
# outside /usr):
#
#   c++ -std=c++17 -O2 detect_box_room.cpp -o detect_box_room $(pkg-config --cflags --libs embodied-perceptron)
cmake_minimum_required(VERSION 3.22)
project(embodied_perceptron_example LANGUAGES CXX)

find_package(EmbodiedPerceptron 0.1 REQUIRED)
add_executable(detect_box_room detect_box_room.cpp)
target_link_libraries(detect_box_room PRIVATE EmbodiedPerceptron::embodied)

// A stand-in for Gazebo's `gz sdf -p FILE` (print a URDF or SDF file as SDF) on libsdformat's own parser, for
// benchmarks/jax_bench.py's jaxsim rows only: rod (jaxsim's model loader) calls `gz sdf --help` and `gz sdf -p FILE`.
// Build: apt-get install libsdformat-dev g++; g++ -O1 -std=c++17 gz_sdf.cc -o DIR/gz $(pkg-config --cflags --libs sdformat12)
#include <sdf/sdf.hh>
#include <iostream>
#include <string>
int main(int argc, char** argv) {
  if (argc >= 3 && std::string(argv[1]) == "sdf" && std::string(argv[2]) == "--help") return 0;
  if (argc != 4 || std::string(argv[1]) != "sdf" || std::string(argv[2]) != "-p") { std::cerr << "usage: gz sdf -p FILE\n"; return 2; }
  sdf::Root root;
  sdf::Errors errors = root.Load(argv[3]);
  for (const auto& e : errors) std::cerr << e << "\n";
  if (!root.Element()) return 1;
  std::cout << root.Element()->ToString("") << std::flush;
  return 0;  // warnings (unknown tags) are printed, as gz does, and do not fail
}

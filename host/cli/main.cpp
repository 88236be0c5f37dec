#include "commands.hpp"

int main(int argc, char** argv) { return quatvk::cli::run(argc, argv); }

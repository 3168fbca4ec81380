// The one translation unit that compiles tinygltf's implementation (loader and writer).
#define TINYGLTF_IMPLEMENTATION
#include <tiny_gltf.h>

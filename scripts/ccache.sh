# Sourced by scripts/setup.sh and scripts/test.sh: the CMake arguments that compile through
# ccache when it is installed, in DELTAEST_CCACHE_ARGS (empty without ccache). The wheel's build
# (pip) and the test command's portable build compile the library's sources with the same flags;
# with one compiler name (ccache hashes it: `c++` for both) and paths taken relative to the
# repository (CCACHE_BASEDIR: both build directories lie two levels below it), the second build
# is served from the first's cache.
if command -v ccache > /dev/null; then
  export CCACHE_BASEDIR="$PWD"
  DELTAEST_CCACHE_ARGS="-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER=c++"
else
  DELTAEST_CCACHE_ARGS=""
fi

drumlab_add_test(cli_test SOURCES cli_test.cpp LIBS drumlab::core)
add_dependencies(cli_test drumlab)

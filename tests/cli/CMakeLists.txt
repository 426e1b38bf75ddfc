drumlab_add_test(cli_test SOURCES cli_test.cpp LIBS drumlab::core)
add_dependencies(cli_test drumlab)
drumlab_add_test(cli_import_test SOURCES import_contract_test.cpp LIBS drumlab::thermography drumlab::core)
add_dependencies(cli_import_test drumlab)

# The camera formats, one word per row of the format table (thermography/src/formats/format_table.cpp):
# each names its source file formats/<name>.cpp and its fuzz target fuzz_thermography_<name>.
# Test FormatTable.MatchesCMakeList checks this list against the table's fuzz_target column.
set(DRUMLAB_THERMOGRAPHY_FORMATS flir_jpeg seq csq tlinear_tiff tlinear_png csv thermimage_raw)

// The camera formats drumlab reads, by name (the format table, thermography/src/formats/;
// docs/thermography.md "Formats").
#ifndef DRUMLAB_THERMOGRAPHY_FORMATS_H_
#define DRUMLAB_THERMOGRAPHY_FORMATS_H_

#include <filesystem>
#include <string>
#include <vector>

namespace drumlab::thermography {

// The format of a file ("flir_jpeg", "seq", "csq", "tiff", "png", "thermimage_raw", "csv"), from
// its first bytes or, for headerless exports, its name. InputError naming the file, its first
// bytes and extension when no format recognises it.
std::string DetectFormat(const std::filesystem::path& path);
std::vector<std::string> FormatNames();
// "FLIR radiometric JPEG (.jpg .jpeg), ... or CSV matrix (.csv)": for help texts and errors.
std::string SupportedFormatsHelp();
// Names the synthetic writers accept (SynthFormat, `drumlab synth frames --format`).
std::vector<std::string> SynthFormatNames();

}  // namespace drumlab::thermography

#endif  // DRUMLAB_THERMOGRAPHY_FORMATS_H_

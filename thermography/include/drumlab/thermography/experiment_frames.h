// Camera recordings of a whole experimental condition on disk: one sub-folder per repeat plus a
// `recording.toml` manifest (ROI, drum circle, reading interval). The synthetic experiment writes
// it (the measured rise of each repeat rendered as camera frames); calibration jobs read it back
// through the import pipeline, so the embedded dataset exercises the real readers end to end.
//
//   <folder>/recording.toml   roi = "X,Y,W,H", drum = "CX,CY,R", every_s, end_s, format, ...
//   <folder>/repeat_1/...     a SEQ/CSQ file or single-frame files, in time order
//   <folder>/repeat_2/...
//   <folder>/flow/...         optional: the flow recording, the bed at the camera's frame rate
//                             (manifest: flow = "flow", flow_frame_rate_hz, flow_frames; a
//                             manifest without them has none; rotation = "ccw" | "cw", default ccw)
#ifndef DRUMLAB_THERMOGRAPHY_EXPERIMENT_FRAMES_H_
#define DRUMLAB_THERMOGRAPHY_EXPERIMENT_FRAMES_H_

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "drumlab/core/curves.h"
#include "drumlab/thermography/flow.h"
#include "drumlab/thermography/synth.h"

namespace drumlab::thermography {

// The camera's view of one synthetic condition: a `width_px` x 3/4 frame with the drum centred,
// the parametric bed filled to the paper's ratio for `particles` (18/27/36 % of the cross-section
// at 400/600/800, section 2.1), back wall at `background_K`, ring at `ring_K`.
SceneOptions ConditionScene(int width_px, int particles, double background_K, double ring_K, std::uint64_t seed);

// The bed a DEM made, for a condition's recordings: thermography knows no solver, so the caller
// projects the particles (calibration/bed_render.h does it from a stored window's bed frames).
struct ConditionBed {
  std::size_t frames = 0;      // bed frames, taken at frame_rate_hz
  double frame_rate_hz = 0.0;  // the camera's
  // Bed frame `frame` as discs (ProjectParticles), each particle at the bed's mean temperature
  // bed_K plus its own deviation from the mean at reading `reading` of the curve.
  std::function<std::vector<Particle>(std::size_t frame, std::size_t reading, double bed_K)> particles;
};

// Renders every repeat of `curve` (curve.repeats_K[r][k] is the rise at curve.time_s[k]) as one
// recording in `format`, writes the manifest, and returns the ROI used. Each repeat gets its own
// noise seed (scene.seed + repeat).
// Without `bed`: the scene's parametric bed at `scene.background_K` + rise, linear between
// readings; the ROI is the scene's suggested bed ROI.
// With `bed`: reading k of repeat r shows bed frame (r x readings + k) mod bed->frames, its mean at
// background + rise; the ROI is the largest square (up to 40 px) about the bed's centre that is
// at least 80 % bed in every bed frame. The folder also gets the flow recording, sub-folder
// `flow`: every bed frame at the camera's rate, stamped from the last reading on, at the mean
// curve's last rise (a hot bed, so that it stands out from the back wall).
Roi WriteConditionRecordings(const ExperimentCurve& curve, const SceneOptions& scene, SynthFormat format,
                             const std::filesystem::path& folder, const ConditionBed* bed = nullptr);

// The flow recording a condition folder's manifest names; nullopt when it names none.
struct FlowRecording {
  std::filesystem::path dir;  // the recording's folder (inside the condition folder)
  double frame_rate_hz = 0.0;
  int frames = 0;
  std::string format;
  DrumCircle drum;            // the manifest's drum circle
  RotationSense rotation = RotationSense::kCounterClockwise;
  Roi curve_roi;              // the manifest's ROI, whose mean the repeats' curves are
};
std::optional<FlowRecording> ConditionFlowRecording(const std::filesystem::path& folder);

// The flow observables of a condition folder's flow recording: every frame through AnalyseBed
// with `bed` on the manifest's drum circle and rotation sense, summarised (flow.h); nullopt when
// the manifest names no flow recording. InputError naming the folder or manifest key otherwise.
std::optional<FlowSummary> ImportConditionFlow(const std::filesystem::path& folder, const BedOptions& bed = {},
                                               int threads = 1);

// Imports every repeat of a condition folder, samples each at the manifest's reading times and
// aggregates the repeats (rise over each repeat's first reading, std with ddof 1, n).
// Throws InputError naming the folder or manifest line when something is missing.
ExperimentCurve ImportConditionRecordings(const std::filesystem::path& folder, const std::string& condition,
                                          double rpm, int particles, int threads = 1);

}  // namespace drumlab::thermography

#endif  // DRUMLAB_THERMOGRAPHY_EXPERIMENT_FRAMES_H_

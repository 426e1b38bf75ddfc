// SEQ and CSQ: concatenated FFF frames, indexed on open (every frame header and directory
// validated; a spurious "FFF\0" inside pixel data is rejected), pixels read on demand.
#include <algorithm>
#include <cstring>
#include <limits>

#include "bytes.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/thermography/readers.h"
#include "fff.h"
#include "multi_frame_source.h"

namespace drumlab::thermography {

using detail::ByteView;
using detail::Fail;

struct MultiFrameFile::Source {
  std::unique_ptr<InputFile> file;  // file source
  std::vector<std::uint8_t> mem;    // or an in-memory buffer
  std::uint64_t size = 0;
  std::string name;
  void Read(std::uint64_t off, std::size_t n, std::uint8_t* dst) const {
    if (off > size || n > size - off)
      Fail(name, off, "truncated: expected " + std::to_string(n) + " bytes, file has " + std::to_string(size));
    if (file) file->Read(off, n, dst);
    else std::memcpy(dst, mem.data() + off, n);
  }
};

MultiFrameFile::MultiFrameFile(MultiFrameFile&&) noexcept = default;
MultiFrameFile& MultiFrameFile::operator=(MultiFrameFile&&) noexcept = default;
MultiFrameFile::~MultiFrameFile() = default;

MultiFrameFile MultiFrameFile::Open(const std::filesystem::path& path) {
  MultiFrameFile f;
  f.name_ = path.string();
  f.source_ = std::make_unique<Source>();
  f.source_->name = f.name_;
  f.source_->file = std::make_unique<InputFile>(path, std::numeric_limits<std::uint64_t>::max(), "recording");
  f.source_->size = f.source_->file->size();
  f.Index();
  return f;
}

MultiFrameFile MultiFrameFile::FromBuffer(std::vector<std::uint8_t> bytes, std::string name) {
  MultiFrameFile f;
  f.name_ = std::move(name);
  f.source_ = std::make_unique<Source>();
  f.source_->name = f.name_;
  f.source_->size = bytes.size();
  f.source_->mem = std::move(bytes);
  f.Index();
  return f;
}

void MultiFrameFile::Index() {
  const std::uint64_t size = source_->size;
  if (size == 0) Fail(name_, 0, "empty file, expected an FFF frame");
  std::vector<std::uint8_t> head;
  bool& ends_with_eoi = ends_with_eoi_;
  if (size >= 2) {
    std::uint8_t tail[2];
    source_->Read(size - 2, 2, tail);
    ends_with_eoi = tail[0] == 0xff && tail[1] == 0xd9;
  }
  // Validates a frame candidate at `p`; on success stores it. Returns false with the reason.
  auto try_frame = [&](std::uint64_t p, std::string* why, std::uint64_t* why_off, detail::FffHeader* h) {
    const std::uint64_t avail = size - p;
    head.resize(static_cast<std::size_t>(std::min<std::uint64_t>(avail, detail::kFffHeaderSize)));
    source_->Read(p, head.size(), head.data());
    ByteView hv(head, name_, p);
    if (head.size() == detail::kFffHeaderSize && std::memcmp(head.data(), "FFF", 4) == 0) {
      // Read the directory as well (bounded by the file), then validate everything.
      ByteView t = hv;
      std::uint32_t dir = t.U32(0x18, "dir"), cnt = t.U32(0x1c, "count");
      if (t.U32(0x14, "version") >= 200 || t.U32(0x14, "version") < 100) {
        t.set_big_endian(true);
        dir = t.U32(0x18, "dir");
        cnt = t.U32(0x1c, "count");
      }
      const std::uint64_t need = std::uint64_t{dir} + std::uint64_t{std::min<std::uint32_t>(cnt, 4096)} * 32;
      if (need > detail::kFffHeaderSize && need <= avail) {
        head.resize(static_cast<std::size_t>(need));
        source_->Read(p, head.size(), head.data());
      }
    }
    return detail::TryParseFffHeader(ByteView(head, name_, p), h, why, why_off, avail, ends_with_eoi);
  };
  std::uint64_t p = 0;
  std::string why;
  std::uint64_t why_off = 0;
  detail::FffHeader h;
  std::vector<std::uint8_t> scan;
  while (p < size) {
    if (try_frame(p, &why, &why_off, &h)) {
      if (offsets_.empty()) format_ = (h.origin.rfind("RTP", 0) == 0 || h.version == 101) ? "csq" : "seq";
      offsets_.push_back(p);
      extents_.push_back(h.extent);
      p += h.extent;
      continue;
    }
    // A frame must start here if the magic is here (first frame, or right after the previous
    // frame's last record): its failure is the file's failure (truncated or corrupt frame).
    const bool magic_here = head.size() >= 4 && std::memcmp(head.data(), "FFF", 4) == 0;
    if (offsets_.empty() || magic_here) Fail(name_, why_off, why + " (frame " + std::to_string(offsets_.size()) + ")");
    // Otherwise look for the next valid frame header (padding between frames); a spurious
    // "FFF\0" inside pixel data fails validation and is skipped.
    std::uint64_t q = p;
    bool found = false;
    bool nonzero = false;
    const std::size_t kChunk = 1 << 16;
    while (q < size && !found) {
      scan.resize(static_cast<std::size_t>(std::min<std::uint64_t>(kChunk + 3, size - q)));
      source_->Read(q, scan.size(), scan.data());
      for (std::size_t i = 0; i + 4 <= scan.size() && i < kChunk; ++i) {
        if (scan[i] != 0) nonzero = true;
        if (scan[i] == 'F' && std::memcmp(scan.data() + i, "FFF", 4) == 0) {
          std::string w2;
          std::uint64_t o2 = 0;
          detail::FffHeader h2;
          if (try_frame(q + i, &w2, &o2, &h2)) {
            p = q + i;
            found = true;
            break;
          }
        }
      }
      for (std::size_t i = std::min(scan.size(), kChunk); i < scan.size(); ++i) nonzero |= scan[i] != 0;
      if (!found) q += kChunk;
    }
    if (!found) {
      if (nonzero) Fail(name_, p, "expected another FFF frame header: " + std::to_string(size - p) +
                                      " bytes after the last frame are not a frame (truncated or corrupt?)");
      break;  // zero padding at the end
    }
  }
}

void MultiFrameFile::Read(std::size_t i, Frame* frame, bool pixels) const {
  if (i >= offsets_.size()) throw std::out_of_range(name_ + ": frame index " + std::to_string(i) + " out of range");
  thread_local std::vector<std::uint8_t> buffer;
  buffer.resize(static_cast<std::size_t>(extents_[i]));
  source_->Read(offsets_[i], buffer.size(), buffer.data());
  detail::DecodeFffFrame(ByteView(buffer, name_, offsets_[i]), frame, pixels,
                         ends_with_eoi_ && i + 1 == offsets_.size());
  frame->source.assign(name_).append("#").append(std::to_string(i));  // reuses the string's capacity
}

namespace detail {
namespace {

class MultiFrameSource final : public FrameSource {
 public:
  explicit MultiFrameSource(MultiFrameFile file) : file_(std::move(file)) {}
  std::size_t size() const override { return file_.size(); }
  bool single_frame() const override { return false; }
  void Read(std::size_t i, Frame* frame, bool pixels) const override { file_.Read(i, frame, pixels); }

 private:
  MultiFrameFile file_;
};

}  // namespace

std::unique_ptr<FrameSource> OpenMultiFrameFile(const std::filesystem::path& path, const ReadOptions&) {
  return std::make_unique<MultiFrameSource>(MultiFrameFile::Open(path));
}

void FuzzMultiFrameFile(std::span<const std::uint8_t> data, const char* name,
                        const std::function<void(const Frame&)>& use) {
  const MultiFrameFile m = MultiFrameFile::FromBuffer(std::vector<std::uint8_t>(data.begin(), data.end()), name);
  Frame f;
  for (std::size_t i = 0; i < m.size() && i < 4; ++i) {
    m.Read(i, &f);
    use(f);
  }
}

}  // namespace detail
}  // namespace drumlab::thermography

// RGB-D recordings on disk, the format `simulate-demo` writes and the imitation chain reads
// (docs/recording-format.md): colour/000000.png ..., depth/000000.png ... (16-bit, aligned to
// colour, metres = value * depth_scale), intrinsics.json in the RealSense style, timestamps.csv.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/image.h"

namespace cad2skill::recording {

// intrinsics.json: the colour stream's pinhole model (depth is aligned to it).
struct StreamIntrinsics {
  CameraIntrinsics camera;              // width, height, fx, fy, ppx (cx), ppy (cy)
  std::string model = "brown_conrady";  // RealSense's name for OpenCV's k1 k2 p1 p2 k3
  std::array<double, 5> coeffs{0, 0, 0, 0, 0};
  double depth_scale = 0.001;  // metres per depth unit (RealSense D400: 1 mm)
};

std::string IntrinsicsToJson(const StreamIntrinsics& intrinsics);
// Throws Error naming the file and the key that is missing or wrong.
StreamIntrinsics ReadStreamIntrinsics(const std::filesystem::path& file);

struct FrameFiles {
  int index = 0;
  double timestamp_s = 0;
  std::filesystem::path color, depth;  // color empty when the colour stream is a video
};

struct VideoReader;
struct BagSource;

struct Recording {
  std::filesystem::path dir;
  StreamIntrinsics intrinsics;
  std::vector<FrameFiles> frames;      // in index order
  std::filesystem::path color_video;   // set when colour comes from a video file
  std::shared_ptr<VideoReader> video;  // its decoder (frames read in order are not re-seeked)
  std::shared_ptr<BagSource> bag;      // set for a RealSense .bag (dir is then the file)
  double fps() const;                  // from the timestamps' median step
};

// Opens a recording folder and checks it: every colour frame has a depth frame and a timestamp
// and the other way round (the error lists the frames that are missing), indices start at 0
// without gaps, timestamps increase. Frame sizes are checked when frames are read. Instead of
// color/, the colour stream may be one video file `color.mp4` (or .avi, .mkv, .mov) beside
// depth/: its frame count must equal the depth frames', and without timestamps.csv the times
// come from the video's frame rate. A `.bag` file is read as a RealSense recording
// (recording/realsense_bag.h): depth registered to colour, frames paired by time.
Recording OpenRecording(const std::filesystem::path& dir);

// Colour as 8-bit RGB (3 channels); throws Error naming the file when it cannot be decoded or
// its size is not the intrinsics'.
Image<std::uint8_t> ReadColor(const Recording& rec, const FrameFiles& frame);
// Raw 16-bit depth units, and metres (0 where invalid).
Image<std::uint16_t> ReadDepthRaw(const Recording& rec, const FrameFiles& frame);
Image<float> ReadDepthMetres(const Recording& rec, const FrameFiles& frame);

// Writes frames of a recording; every file is written to a temporary name and renamed, and
// timestamps.csv and intrinsics.json are rewritten by Finish, so an interrupted writer leaves
// whole frames only.
class RecordingWriter {
 public:
  RecordingWriter(const std::filesystem::path& dir, const StreamIntrinsics& intrinsics);
  // `color`: 8-bit RGB; `depth`: raw units. Sizes must match the intrinsics.
  void WriteFrame(int index, const Image<std::uint8_t>& color, const Image<std::uint16_t>& depth);
  // Both files of frame `index` exist (a resumed run skips it).
  bool HasFrame(int index) const;
  void Finish(const std::vector<double>& timestamps_s);

 private:
  std::filesystem::path dir_;
  StreamIntrinsics intrinsics_;
};

// `cad2skill recording info`: the source (folder, colour video or RealSense bag), frames, rate,
// size, intrinsics, depth scale, and the valid depth share over `sample_frames` frames spread
// over the recording (every frame is read: a broken one is named).
std::string DescribeRecording(const Recording& recording, int sample_frames = 10);
// `cad2skill recording convert`: any recording to the folder format (a bag's depth registered
// to colour as it is read). Frames already written are kept (a resumed conversion).
void ConvertToFolder(const Recording& recording, const std::filesystem::path& out);

std::string FrameName(int index);  // "000042"
// "3, 7, 12" (the first ten, then the count): frame lists in error messages.
std::string ListIndices(const std::vector<int>& indices);

}  // namespace cad2skill::recording

#pragma once
/// VTK XML PolyData (.vtp) and CSV centerlines (issue 3). The .vtp reader covers what VMTK and
/// 3D Slicer write: inline (ascii or base64 "binary") and appended (raw or base64) data, with or
/// without vtkZLibDataCompressor compression, UInt32 or UInt64 headers, little or big endian;
/// Points, Polys, Lines and point-data arrays. Not for the haptic path.

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "angioforce/math.hpp"

namespace af {

/// The parts of one .vtp file that angioforce uses (all pieces concatenated).
struct PolyData {
  std::vector<Vec3> points;             ///< in the file's units
  std::vector<std::vector<int>> polys;  ///< point indices per polygon
  std::vector<std::vector<int>> lines;  ///< point indices per polyline
  /// point-data arrays by name: first component of each tuple, one value per point
  std::map<std::string, std::vector<double>> point_data;
};

/// Reads a .vtp file. Throws MeshError naming the file and the problem (XML error, unknown
/// encoding, corrupt zlib block, array shorter than declared, index out of range, non-finite
/// point coordinates).
PolyData read_vtp(const std::filesystem::path& path);

/// How `write_vtp` encodes its arrays (for tests and tools).
struct VtpWriteOptions {
  enum class Format { kAscii, kBinaryInline, kAppendedRaw, kAppendedBase64 };
  Format format = Format::kAppendedBase64;
  bool compress = false;           ///< vtkZLibDataCompressor (not with kAscii)
  bool header_uint64 = false;      ///< header_type="UInt64" instead of UInt32
  std::size_t block_size = 32768;  ///< [bytes] uncompressed block size when compressing
};

/// Writes `pd` as a .vtp file (points Float64, connectivity/offsets Int64, point data Float64).
void write_vtp(const std::filesystem::path& path, const PolyData& pd, const VtpWriteOptions& opt);

/// Centerline polylines with optional radius per point.
struct Polylines {
  std::vector<std::vector<Vec3>> lines;     ///< [file units, or m after scaling]
  std::vector<std::vector<double>> radius;  ///< same shape as lines, or empty when absent
};

/// Reads a centerline: .vtp (Lines; radius from point array MaximumInscribedSphereRadius, else
/// "Radius", else none) or .csv (`x,y,z,radius` per row, optional header row, optional 5th
/// column `line` with an integer polyline id; rows of one line are consecutive). Throws
/// MeshError naming file and line.
Polylines read_centerline(const std::filesystem::path& path);

}  // namespace af

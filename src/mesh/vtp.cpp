// VTK XML PolyData reader and writer with pugixml and zlib. Hand-written on top of those two
// because VTK itself is far too big a dependency for reading a few arrays; the format is
// documented at https://docs.vtk.org/en/latest/design_documents/VTKFileFormats.html.
#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <optional>
#include <pugixml.hpp>
#include <sstream>

#include "angioforce/input_limits.hpp"
#include "angioforce/mesh/polydata.hpp"
#include "angioforce/mesh/surface.hpp"

namespace af {
namespace {

struct Ctx {
  std::string file;
  bool big_endian = false;
  int header_bytes = 4;
  bool compressed = false;
  std::string appended;  // bytes after '_' (raw) or base64 text after '_'
  bool appended_base64 = false;
  bool has_appended = false;
  std::vector<std::size_t> appended_offsets;  // sorted, for slicing base64 arrays
};

[[noreturn]] void fail(const Ctx& c, const std::string& what) {
  throw MeshError(c.file + ": " + what);
}

// a * b, or nullopt when the product does not fit in size_t
std::optional<std::size_t> mul(std::size_t a, std::size_t b) {
  std::size_t r = 0;
  if (__builtin_mul_overflow(a, b, &r)) return std::nullopt;
  return r;
}

// deflate expands at most 1032:1 (zlib's documented limit), so a block of `csize` compressed
// bytes can never hold more than this many bytes
constexpr std::uint64_t kMaxInflateRatio = 1032;

int type_size(const std::string& t) {
  if (t == "Int8" || t == "UInt8") return 1;
  if (t == "Int16" || t == "UInt16") return 2;
  if (t == "Int32" || t == "UInt32" || t == "Float32") return 4;
  if (t == "Int64" || t == "UInt64" || t == "Float64") return 8;
  return 0;
}

// base64 decoder that accepts several padded encodings one after another (VTK encodes the
// compression header and the data separately)
bool base64_decode(const char* s, std::size_t n, std::string& out) {
  auto val = [](unsigned char ch) -> int {
    if (ch >= 'A' && ch <= 'Z') return ch - 'A';
    if (ch >= 'a' && ch <= 'z') return ch - 'a' + 26;
    if (ch >= '0' && ch <= '9') return ch - '0' + 52;
    if (ch == '+') return 62;
    if (ch == '/') return 63;
    return -1;
  };
  int quad[4];
  int q = 0;
  int pad = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned char ch = static_cast<unsigned char>(s[i]);
    if (std::isspace(ch)) continue;
    if (ch == '=') {
      quad[q++] = 0;
      ++pad;
    } else {
      if (pad > 0) return false;
      const int v = val(ch);
      if (v < 0) return false;
      quad[q++] = v;
    }
    if (q == 4) {
      const std::uint32_t w = (std::uint32_t(quad[0]) << 18) | (std::uint32_t(quad[1]) << 12) |
                              (std::uint32_t(quad[2]) << 6) | std::uint32_t(quad[3]);
      out.push_back(char((w >> 16) & 0xff));
      if (pad < 2) out.push_back(char((w >> 8) & 0xff));
      if (pad < 1) out.push_back(char(w & 0xff));
      q = 0;
      pad = 0;
    }
  }
  return q == 0;
}

void base64_encode(const std::string& in, std::string& out) {
  static const char* tbl = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const std::uint32_t w = (std::uint32_t(static_cast<unsigned char>(in[i])) << 16) |
                            (std::uint32_t(static_cast<unsigned char>(in[i + 1])) << 8) |
                            std::uint32_t(static_cast<unsigned char>(in[i + 2]));
    out += tbl[(w >> 18) & 63];
    out += tbl[(w >> 12) & 63];
    out += tbl[(w >> 6) & 63];
    out += tbl[w & 63];
  }
  if (i < in.size()) {
    std::uint32_t w = std::uint32_t(static_cast<unsigned char>(in[i])) << 16;
    if (i + 1 < in.size()) w |= std::uint32_t(static_cast<unsigned char>(in[i + 1])) << 8;
    out += tbl[(w >> 18) & 63];
    out += tbl[(w >> 12) & 63];
    out += (i + 1 < in.size()) ? tbl[(w >> 6) & 63] : '=';
    out += '=';
  }
}

std::uint64_t read_uint(const Ctx& c, const char* p, int nbytes) {
  std::uint64_t v = 0;
  for (int k = 0; k < nbytes; ++k) {
    const int idx = c.big_endian ? k : nbytes - 1 - k;
    v = (v << 8) | static_cast<unsigned char>(p[idx]);
  }
  return v;
}

// converts `count` values of `type` at p (file byte order) to double
void convert(const Ctx& c, const std::string& type, const char* p, std::size_t count,
             std::vector<double>& out) {
  const int ts = type_size(type);
  out.resize(count);
  char buf[8];
  for (std::size_t i = 0; i < count; ++i) {
    const char* e = p + i * ts;
    for (int k = 0; k < ts; ++k) buf[k] = c.big_endian ? e[ts - 1 - k] : e[k];
    double v = 0;
    if (type == "Float64") {
      std::memcpy(&v, buf, 8);
    } else if (type == "Float32") {
      float f;
      std::memcpy(&f, buf, 4);
      v = f;
    } else if (type == "Int8") {
      v = static_cast<std::int8_t>(buf[0]);
    } else if (type == "UInt8") {
      v = static_cast<std::uint8_t>(buf[0]);
    } else if (type == "Int16") {
      std::int16_t x;
      std::memcpy(&x, buf, 2);
      v = x;
    } else if (type == "UInt16") {
      std::uint16_t x;
      std::memcpy(&x, buf, 2);
      v = x;
    } else if (type == "Int32") {
      std::int32_t x;
      std::memcpy(&x, buf, 4);
      v = x;
    } else if (type == "UInt32") {
      std::uint32_t x;
      std::memcpy(&x, buf, 4);
      v = x;
    } else if (type == "Int64") {
      std::int64_t x;
      std::memcpy(&x, buf, 8);
      v = static_cast<double>(x);
    } else {
      std::uint64_t x;
      std::memcpy(&x, buf, 8);
      v = static_cast<double>(x);
    }
    out[i] = v;
  }
}

// decodes a binary block stream (header + data, compressed or not) into the array's raw bytes;
// `avail` is how many bytes the stream has, `needed` how many bytes the array's declared values
// take (an upper bound on what is decompressed, checked before allocating)
std::string decode_stream(const Ctx& c, const std::string& name, const char* p, std::size_t avail,
                          std::uint64_t needed) {
  const int hb = c.header_bytes;
  std::string raw;
  if (!c.compressed) {
    if (avail < std::size_t(hb)) fail(c, "array \"" + name + "\": data ends inside its header");
    const std::uint64_t nbytes = read_uint(c, p, hb);
    if (nbytes > avail - hb) {
      fail(c, "array \"" + name + "\": header says " + std::to_string(nbytes) + " bytes but only " +
                  std::to_string(avail - hb) + " follow (truncated)");
    }
    raw.assign(p + hb, nbytes);
    return raw;
  }
  if (avail < std::size_t(3 * hb)) {
    fail(c, "array \"" + name + "\": data ends inside its compression header");
  }
  const std::uint64_t nblocks = read_uint(c, p, hb);
  const std::uint64_t block_size = read_uint(c, p + hb, hb);
  const std::uint64_t last_size = read_uint(c, p + 2 * hb, hb);
  if (nblocks > (avail - 3 * hb) / hb) {
    fail(c, "array \"" + name + "\": compression header says " + std::to_string(nblocks) +
                " blocks, more than the data holds (truncated or corrupt)");
  }
  // the decompressed size the header declares, before any allocation: at most what the
  // declared values need, and at most what the compressed bytes can inflate to
  const std::uint64_t last_usize = last_size != 0 ? last_size : block_size;
  std::uint64_t total = 0;
  std::uint64_t total_csize = 0;
  if (nblocks > 0 && (__builtin_mul_overflow(nblocks - 1, block_size, &total) ||
                      __builtin_add_overflow(total, last_usize, &total))) {
    total = ~std::uint64_t(0);
  }
  for (std::uint64_t b = 0; b < nblocks; ++b) {
    if (__builtin_add_overflow(total_csize, read_uint(c, p + (3 + b) * hb, hb), &total_csize) ||
        total_csize > avail) {
      break;  // the block loop below names the block that overruns
    }
  }
  if (total > needed) {
    fail(c, "array \"" + name + "\": compression header declares " + std::to_string(total) +
                " bytes, more than the " + std::to_string(needed) +
                " its declared values take (corrupt)");
  }
  if (total > total_csize * kMaxInflateRatio + 1024) {
    fail(c, "array \"" + name + "\": compression header declares " + std::to_string(total) +
                " bytes, more than its " + std::to_string(total_csize) +
                " compressed bytes can hold (corrupt)");
  }
  raw.reserve(static_cast<std::size_t>(total));
  std::size_t off = 3 * hb + nblocks * hb;
  for (std::uint64_t b = 0; b < nblocks; ++b) {
    const std::uint64_t csize = read_uint(c, p + (3 + b) * hb, hb);
    const std::uint64_t usize = (b + 1 == nblocks && last_size != 0) ? last_size : block_size;
    if (csize > avail - off) {
      fail(c, "array \"" + name + "\": zlib block " + std::to_string(b) + " says " +
                  std::to_string(csize) + " bytes but only " + std::to_string(avail - off) +
                  " follow (truncated)");
    }
    if (usize > csize * kMaxInflateRatio + 1024) {
      fail(c, "array \"" + name + "\": zlib block " + std::to_string(b) + " of " +
                  std::to_string(csize) + " bytes cannot hold the " + std::to_string(usize) +
                  " bytes its header declares (corrupt)");
    }
    const std::size_t start = raw.size();
    raw.resize(start + usize);
    uLongf dest = static_cast<uLongf>(usize);
    const int rc = uncompress(reinterpret_cast<Bytef*>(raw.data() + start), &dest,
                              reinterpret_cast<const Bytef*>(p + off), static_cast<uLong>(csize));
    if (rc != Z_OK || dest != usize) {
      fail(c, "array \"" + name + "\": corrupt zlib block " + std::to_string(b) + " of " +
                  std::to_string(nblocks) + " (" +
                  (rc == Z_DATA_ERROR  ? "invalid compressed data"
                   : rc == Z_BUF_ERROR ? "decompressed size does not match the header"
                   : rc == Z_OK        ? "decompressed size does not match the header"
                                       : "zlib error " + std::to_string(rc)) +
                  ")");
    }
    off += csize;
  }
  return raw;
}

// one DataArray as doubles: count = tuples * components
std::vector<double> read_array(const Ctx& c, const pugi::xml_node& da, std::size_t n_tuples,
                               int n_comp_expected) {
  const std::string name = excerpt(da.attribute("Name").as_string("(unnamed)"));
  const std::string type = da.attribute("type").as_string("");
  const std::string format = da.attribute("format").as_string("ascii");
  const int n_comp = da.attribute("NumberOfComponents").as_int(1);
  if (type_size(type) == 0)
    fail(c, "array \"" + name + "\": unknown type \"" + excerpt(type) + "\"");
  if (n_comp < 1) fail(c, "array \"" + name + "\": NumberOfComponents < 1");
  if (n_comp_expected > 0 && n_comp != n_comp_expected) {
    fail(c, "array \"" + name + "\" has " + std::to_string(n_comp) + " components, expected " +
                std::to_string(n_comp_expected));
  }
  const auto count_or = mul(n_tuples, static_cast<std::size_t>(n_comp));
  if (!count_or) {
    fail(c, "array \"" + name + "\": " + std::to_string(n_tuples) + " tuples of " +
                std::to_string(n_comp) + " components overflow the size arithmetic");
  }
  const std::size_t count = *count_or;
  const std::size_t ts = type_size(type);
  // bytes the declared values take (saturated: compared with what the file holds, never
  // allocated)
  const std::uint64_t needed = mul(count, ts).value_or(~std::size_t(0));
  std::vector<double> out;
  if (format == "ascii") {
    const char* s = da.child_value();
    char* end = nullptr;
    // every value takes at least two characters: reserve what the text can hold, not what
    // the count declares
    out.reserve(std::min(count, std::strlen(s) / 2 + 1));
    for (;;) {
      while (*s && std::isspace(static_cast<unsigned char>(*s))) ++s;
      if (!*s) break;
      const double v = std::strtod(s, &end);
      if (end == s) fail(c, "array \"" + name + "\": not a number in ascii data");
      out.push_back(v);
      s = end;
    }
    if (out.size() < count) {
      fail(c, "array \"" + name + "\" has " + std::to_string(out.size()) + " values, expected " +
                  std::to_string(count));
    }
    out.resize(count);
    return out;
  }
  std::string raw;
  if (format == "binary") {
    std::string bytes;
    const char* s = da.child_value();
    if (!base64_decode(s, std::strlen(s), bytes)) {
      fail(c, "array \"" + name + "\": invalid base64 data");
    }
    raw = decode_stream(c, name, bytes.data(), bytes.size(), needed);
  } else if (format == "appended") {
    if (!c.has_appended) fail(c, "array \"" + name + "\" is appended but there is no AppendedData");
    const std::size_t offset = da.attribute("offset").as_ullong(~0ull);
    if (offset >= c.appended.size()) {
      fail(c, "array \"" + name + "\": appended offset " + std::to_string(offset) +
                  " is past the end of the appended data");
    }
    if (c.appended_base64) {
      auto it = std::upper_bound(c.appended_offsets.begin(), c.appended_offsets.end(), offset);
      const std::size_t stop = it == c.appended_offsets.end() ? c.appended.size() : *it;
      std::string bytes;
      if (!base64_decode(c.appended.data() + offset, stop - offset, bytes)) {
        fail(c, "array \"" + name + "\": invalid base64 appended data");
      }
      raw = decode_stream(c, name, bytes.data(), bytes.size(), needed);
    } else {
      raw = decode_stream(c, name, c.appended.data() + offset, c.appended.size() - offset, needed);
    }
  } else {
    fail(c, "array \"" + name + "\": unknown format \"" + excerpt(format) + "\"");
  }
  if (raw.size() / ts < count) {
    fail(c, "array \"" + name + "\" holds " + std::to_string(raw.size() / ts) +
                " values, expected " + std::to_string(count));
  }
  convert(c, type, raw.data(), count, out);
  return out;
}

pugi::xml_node find_array(const pugi::xml_node& parent, const char* name) {
  for (auto da : parent.children("DataArray")) {
    if (std::strcmp(da.attribute("Name").as_string(""), name) == 0) return da;
  }
  return {};
}

void read_cells(const Ctx& c, const pugi::xml_node& piece, const char* tag, std::size_t n_cells,
                std::size_t n_points, int point_base, std::vector<std::vector<int>>& out) {
  if (n_cells == 0) return;
  const pugi::xml_node cells = piece.child(tag);
  if (!cells) fail(c, std::string("Piece declares cells but has no <") + tag + ">");
  const pugi::xml_node conn_node = find_array(cells, "connectivity");
  const pugi::xml_node off_node = find_array(cells, "offsets");
  if (!conn_node || !off_node) fail(c, std::string(tag) + ": needs connectivity and offsets");
  const std::vector<double> offsets = read_array(c, off_node, n_cells, 1);
  // offsets: integers, non-decreasing from 0; the last is the connectivity's length
  double prev_off = 0;
  for (std::size_t i = 0; i < n_cells; ++i) {
    const double o = offsets[i];
    if (!(o >= prev_off) || o != std::floor(o) || o > double(std::uint64_t(1) << 53)) {
      fail(c, std::string(tag) + ": offset " + std::to_string(i) +
                  " is not an integer at least the previous one");
    }
    prev_off = o;
  }
  const std::size_t n_conn = static_cast<std::size_t>(offsets.back());
  const std::vector<double> conn = read_array(c, conn_node, n_conn, 1);
  std::size_t prev = 0;
  for (std::size_t i = 0; i < n_cells; ++i) {
    const std::size_t o = static_cast<std::size_t>(offsets[i]);
    std::vector<int> cell;
    cell.reserve(o - prev);
    for (std::size_t k = prev; k < o; ++k) {
      if (!(conn[k] >= 0 && conn[k] < double(n_points)) || conn[k] != std::floor(conn[k])) {
        fail(c, std::string(tag) + ": cell " + std::to_string(i) + " refers to point " +
                    std::to_string(conn[k]) + " of " + std::to_string(n_points));
      }
      cell.push_back(point_base + static_cast<int>(conn[k]));
    }
    out.push_back(std::move(cell));
    prev = o;
  }
}

}  // namespace

PolyData read_vtp(const std::filesystem::path& path) {
  Ctx c;
  c.file = path.string();
  std::string data = read_regular_file<MeshError>(path);
  // cut the appended block out before XML parsing: raw appended data is not XML
  const std::size_t app = data.find("<AppendedData");
  if (app != std::string::npos) {
    const std::size_t gt = data.find('>', app);
    const std::size_t us = gt == std::string::npos ? gt : data.find('_', gt);
    const std::size_t close = data.rfind("</AppendedData>");
    if (us == std::string::npos || close == std::string::npos || close < us) {
      fail(c, "malformed <AppendedData> (no '_' marker or no closing tag; truncated?)");
    }
    const std::string head = data.substr(app, gt - app);
    c.appended_base64 = head.find("\"base64\"") != std::string::npos;
    c.has_appended = true;
    c.appended = data.substr(us + 1, close - us - 1);
    if (c.appended_base64) {
      // trailing whitespace before the closing tag is not data
      while (!c.appended.empty() && std::isspace(static_cast<unsigned char>(c.appended.back()))) {
        c.appended.pop_back();
      }
    }
    data = data.substr(0, gt + 1) + data.substr(close);
  }
  pugi::xml_document doc;
  const pugi::xml_parse_result res = doc.load_buffer(data.data(), data.size());
  if (!res) {
    fail(c,
         std::string("XML error at byte ") + std::to_string(res.offset) + ": " + res.description());
  }
  const pugi::xml_node root = doc.child("VTKFile");
  if (!root) fail(c, "not a VTK XML file (no <VTKFile>)");
  if (std::strcmp(root.attribute("type").as_string(""), "PolyData") != 0) {
    fail(c, std::string("VTKFile type is \"") + excerpt(root.attribute("type").as_string("")) +
                "\", expected \"PolyData\"");
  }
  c.big_endian =
      std::strcmp(root.attribute("byte_order").as_string("LittleEndian"), "BigEndian") == 0;
  const std::string ht = root.attribute("header_type").as_string("UInt32");
  if (ht == "UInt64") {
    c.header_bytes = 8;
  } else if (ht != "UInt32") {
    fail(c, "unsupported header_type \"" + excerpt(ht) + "\"");
  }
  const std::string comp = root.attribute("compressor").as_string("");
  if (comp == "vtkZLibDataCompressor") {
    c.compressed = true;
  } else if (!comp.empty()) {
    fail(c, "unsupported compressor \"" + excerpt(comp) + "\" (only vtkZLibDataCompressor)");
  }
  if (c.appended_base64) {
    for (auto da : doc.select_nodes("//DataArray[@format='appended']")) {
      c.appended_offsets.push_back(da.node().attribute("offset").as_ullong(0));
    }
    std::sort(c.appended_offsets.begin(), c.appended_offsets.end());
  }
  const pugi::xml_node poly = root.child("PolyData");
  if (!poly) fail(c, "no <PolyData>");
  PolyData pd;
  for (auto piece : poly.children("Piece")) {
    const long long np = piece.attribute("NumberOfPoints").as_llong(-1);
    const long long nl = piece.attribute("NumberOfLines").as_llong(0);
    const long long npoly = piece.attribute("NumberOfPolys").as_llong(0);
    if (np < 0 || nl < 0 || npoly < 0) fail(c, "Piece without valid NumberOfPoints");
    // point indices are int: the pieces together hold at most INT_MAX points
    if (np > std::numeric_limits<int>::max() - static_cast<long long>(pd.points.size())) {
      fail(c, "Piece declares " + std::to_string(np) + " points, more than the reader can index");
    }
    const int base = static_cast<int>(pd.points.size());
    if (np > 0) {
      const pugi::xml_node da = piece.child("Points").child("DataArray");
      if (!da) fail(c, "Piece has points but no <Points><DataArray>");
      const std::vector<double> xyz = read_array(c, da, np, 3);
      for (long long i = 0; i < np; ++i) {
        const Vec3 p(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
        if (!all_finite(p)) {
          fail(c, "point " + std::to_string(base + i) + " has a non-finite coordinate");
        }
        pd.points.push_back(p);
      }
    }
    read_cells(c, piece, "Lines", nl, np, base, pd.lines);
    read_cells(c, piece, "Polys", npoly, np, base, pd.polys);
    for (auto da : piece.child("PointData").children("DataArray")) {
      const std::string name = da.attribute("Name").as_string("");
      if (name.empty()) continue;
      const int ncomp = da.attribute("NumberOfComponents").as_int(1);
      const std::vector<double> v = read_array(c, da, np, ncomp);
      auto& dst = pd.point_data[name];
      dst.resize(base, 0.0);  // arrays missing in earlier pieces read as 0
      for (long long i = 0; i < np; ++i) dst.push_back(v[i * ncomp]);
    }
  }
  for (auto& [name, v] : pd.point_data) v.resize(pd.points.size(), 0.0);
  return pd;
}

namespace {

struct Writer {
  const VtpWriteOptions& opt;
  std::string appended;  // raw bytes or base64 text

  std::string header_bytes(std::uint64_t v) const {
    std::string s;
    const int n = opt.header_uint64 ? 8 : 4;
    for (int k = 0; k < n; ++k) s.push_back(char((v >> (8 * k)) & 0xff));
    return s;
  }

  // block stream (header + data) for `raw`, as VTK writes it; `sep_header` true when the
  // header must be base64-encoded on its own (compressed data)
  void stream(const std::string& raw, std::string& header, std::string& body) const {
    header.clear();
    body.clear();
    if (!opt.compress) {
      header = header_bytes(raw.size());
      body = raw;
      return;
    }
    const std::size_t bs = std::max<std::size_t>(1, opt.block_size);
    const std::size_t nblocks = raw.empty() ? 0 : (raw.size() + bs - 1) / bs;
    const std::size_t last = raw.size() - (nblocks ? (nblocks - 1) * bs : 0);
    std::vector<std::string> blocks;
    for (std::size_t b = 0; b < nblocks; ++b) {
      const std::size_t n = (b + 1 == nblocks) ? last : bs;
      uLongf cap = compressBound(static_cast<uLong>(n));
      std::string out(cap, '\0');
      compress(reinterpret_cast<Bytef*>(out.data()), &cap,
               reinterpret_cast<const Bytef*>(raw.data() + b * bs), static_cast<uLong>(n));
      out.resize(cap);
      blocks.push_back(std::move(out));
    }
    header = header_bytes(nblocks) + header_bytes(bs) + header_bytes(last == bs ? 0 : last);
    for (const auto& b : blocks) {
      header += header_bytes(b.size());
      body += b;
    }
  }

  std::string array(const std::string& name, const std::string& type, int ncomp,
                    const std::string& raw, const std::string& ascii) {
    std::ostringstream os;
    os << "<DataArray type=\"" << type << "\"";
    if (!name.empty()) os << " Name=\"" << name << "\"";
    if (ncomp != 1) os << " NumberOfComponents=\"" << ncomp << "\"";
    using F = VtpWriteOptions::Format;
    std::string h, b;
    if (opt.format == F::kAscii) {
      os << " format=\"ascii\">" << ascii << "</DataArray>\n";
      return os.str();
    }
    stream(raw, h, b);
    if (opt.format == F::kBinaryInline) {
      std::string enc;
      if (opt.compress) {
        base64_encode(h, enc);
        base64_encode(b, enc);
      } else {
        base64_encode(h + b, enc);
      }
      os << " format=\"binary\">" << enc << "</DataArray>\n";
      return os.str();
    }
    os << " format=\"appended\" offset=\"" << appended.size() << "\"/>\n";
    if (opt.format == F::kAppendedRaw) {
      appended += h + b;
    } else if (opt.compress) {
      base64_encode(h, appended);
      base64_encode(b, appended);
    } else {
      base64_encode(h + b, appended);
    }
    return os.str();
  }
};

std::string pack_f64(const std::vector<double>& v) {
  std::string s(v.size() * 8, '\0');
  if (!v.empty()) std::memcpy(s.data(), v.data(), s.size());
  return s;
}

std::string pack_i64(const std::vector<std::int64_t>& v) {
  std::string s(v.size() * 8, '\0');
  if (!v.empty()) std::memcpy(s.data(), v.data(), s.size());
  return s;
}

template <class T>
std::string ascii_of(const std::vector<T>& v) {
  std::ostringstream os;
  os.precision(17);
  for (std::size_t i = 0; i < v.size(); ++i) os << (i ? " " : "") << v[i];
  return os.str();
}

}  // namespace

void write_vtp(const std::filesystem::path& path, const PolyData& pd, const VtpWriteOptions& opt) {
  Writer w{opt, {}};
  std::ostringstream os;
  os << "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" "
        "byte_order=\"LittleEndian\" header_type=\""
     << (opt.header_uint64 ? "UInt64" : "UInt32") << "\"";
  if (opt.compress && opt.format != VtpWriteOptions::Format::kAscii) {
    os << " compressor=\"vtkZLibDataCompressor\"";
  }
  os << ">\n<PolyData>\n<Piece NumberOfPoints=\"" << pd.points.size()
     << "\" NumberOfVerts=\"0\" NumberOfLines=\"" << pd.lines.size()
     << "\" NumberOfStrips=\"0\" NumberOfPolys=\"" << pd.polys.size() << "\">\n";
  os << "<PointData>\n";
  for (const auto& [name, v] : pd.point_data) {
    os << w.array(name, "Float64", 1, pack_f64(v), ascii_of(v));
  }
  os << "</PointData>\n<Points>\n";
  std::vector<double> xyz;
  for (const Vec3& p : pd.points) xyz.insert(xyz.end(), {p.x(), p.y(), p.z()});
  os << w.array("Points", "Float64", 3, pack_f64(xyz), ascii_of(xyz)) << "</Points>\n";
  for (const char* tag : {"Lines", "Polys"}) {
    const auto& cells = std::strcmp(tag, "Lines") == 0 ? pd.lines : pd.polys;
    std::vector<std::int64_t> conn, offs;
    for (const auto& cell : cells) {
      conn.insert(conn.end(), cell.begin(), cell.end());
      offs.push_back(static_cast<std::int64_t>(conn.size()));
    }
    os << "<" << tag << ">\n"
       << w.array("connectivity", "Int64", 1, pack_i64(conn), ascii_of(conn))
       << w.array("offsets", "Int64", 1, pack_i64(offs), ascii_of(offs)) << "</" << tag << ">\n";
  }
  os << "</Piece>\n</PolyData>\n";
  if (opt.format == VtpWriteOptions::Format::kAppendedRaw ||
      opt.format == VtpWriteOptions::Format::kAppendedBase64) {
    os << "<AppendedData encoding=\""
       << (opt.format == VtpWriteOptions::Format::kAppendedRaw ? "raw" : "base64") << "\">\n_"
       << w.appended << "\n</AppendedData>\n";
  }
  os << "</VTKFile>\n";
  const std::string s = os.str();
  std::ofstream f(path, std::ios::binary);
  f.write(s.data(), static_cast<std::streamsize>(s.size()));
  if (!f) throw MeshError(path.string() + ": write failed");
}

}  // namespace af

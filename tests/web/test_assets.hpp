#pragma once
// A temporary asset folder with a secret file beside it and symlinks in and out, for the
// path-traversal tests.
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

namespace af::test {

struct AssetTree {
  std::filesystem::path base, root, secret;
  AssetTree() {
    namespace fs = std::filesystem;
    std::random_device rd;
    base = fs::temp_directory_path() / ("af-web-test-" + std::to_string(rd()));
    root = base / "www";
    fs::create_directories(root / "js");
    fs::create_directories(root / "empty");
    write(root / "index.html", "<!doctype html><title>ok</title>");
    write(root / "js" / "app.js", "console.log('ok');");
    write(root / "style.css", "body{}");
    write(root / ".env", "TOKEN=do-not-serve");
    secret = base / "secret.txt";
    write(secret, "TOP-SECRET-CONTENT");
    fs::create_symlink(secret, root / "link-out");
    fs::create_symlink(root / "js" / "app.js", root / "link-in.js");
    fs::create_directory_symlink(base, root / "dir-out");
  }
  ~AssetTree() {
    std::error_code ec;
    std::filesystem::remove_all(base, ec);
  }
  static void write(const std::filesystem::path& p, const std::string& text) {
    std::ofstream(p, std::ios::binary) << text;
  }
};

}  // namespace af::test

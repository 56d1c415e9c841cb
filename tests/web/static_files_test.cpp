// The asset resolver serves regular files under its root and nothing else.
#include <gtest/gtest.h>

#include "angioforce/web/server.hpp"
#include "test_assets.hpp"

namespace af::web {
namespace {

namespace fs = std::filesystem;

TEST(ResolveAsset, MapsPathsInsideTheRootToFiles) {
  test::AssetTree t;
  int status = 0;
  auto p = resolve_asset(t.root, "/", status);
  ASSERT_TRUE(p);
  EXPECT_EQ(status, 200);
  EXPECT_EQ(*p, fs::canonical(t.root / "index.html"));
  p = resolve_asset(t.root, "/js/app.js?v=3#x", status);
  ASSERT_TRUE(p);
  EXPECT_EQ(*p, fs::canonical(t.root / "js/app.js"));
  p = resolve_asset(t.root, "/js/%61pp.js", status);  // %61 = 'a'
  ASSERT_TRUE(p);
  p = resolve_asset(t.root, "//js///app.js", status);  // empty segments never make it absolute
  ASSERT_TRUE(p);
  EXPECT_EQ(*p, fs::canonical(t.root / "js/app.js"));
  p = resolve_asset(t.root, "/link-in.js", status);  // a symlink that stays inside is fine
  ASSERT_TRUE(p);
}

TEST(ResolveAsset, RefusesTraversalInEveryEncoding) {
  test::AssetTree t;
  for (const char* target :
       {"/../secret.txt", "/js/../../secret.txt", "/%2e%2e/secret.txt", "/%2E%2E/secret.txt",
        "/%2e%2e%2fsecret.txt", "/js/%2e%2e/%2e%2e/secret.txt", "/.%2e/secret.txt",
        "/..%5csecret.txt", "/js\\..\\..\\secret.txt", "/./index.html", "/js/.", "/a%00b", "/a%zz",
        "/a%2", "/a%", "secret.txt", "", "../secret.txt"}) {
    int status = 0;
    EXPECT_FALSE(resolve_asset(t.root, target, status)) << target;
    EXPECT_EQ(status, 400) << target;
  }
}

TEST(ResolveAsset, RefusesSymlinksOutHiddenFilesAndMissingOnes) {
  test::AssetTree t;
  for (const char* target :
       {"/link-out", "/dir-out/secret.txt", "/.env", "/js/.hidden", "/nothing.html", "/empty",
        "/etc/passwd", "//etc/passwd", "/%2fetc%2fpasswd"}) {
    int status = 0;
    EXPECT_FALSE(resolve_asset(t.root, target, status)) << target;
    EXPECT_EQ(status, 404) << target;
  }
}

TEST(ResolveAsset, AbsoluteTargetsStayUnderTheRoot) {
  test::AssetTree t;
  // "/<absolute path of the secret>" is looked up below the root, where it does not exist
  int status = 0;
  std::string target(1, '/');  // (built by append: GCC 12 warns falsely on "/" + string)
  target.append(t.secret.string());
  EXPECT_FALSE(resolve_asset(t.root, target, status));
  EXPECT_EQ(status, 404);
}

TEST(ContentType, FollowsTheExtension) {
  EXPECT_EQ(content_type_for("index.html"), "text/html; charset=utf-8");
  EXPECT_EQ(content_type_for("app.js"), "text/javascript; charset=utf-8");
  EXPECT_EQ(content_type_for("app.CSS"), "text/css; charset=utf-8");
  EXPECT_EQ(content_type_for("app.js.map"), "application/json");
  EXPECT_EQ(content_type_for("favicon.svg"), "image/svg+xml");
  EXPECT_EQ(content_type_for("blob.bin"), "application/octet-stream");
  EXPECT_EQ(content_type_for("README"), "application/octet-stream");
}

TEST(ListenAddress, ParsesHostAndPort) {
  EXPECT_EQ(parse_listen_address("127.0.0.1:8080"),
            std::make_pair(std::string("127.0.0.1"), std::uint16_t{8080}));
  EXPECT_EQ(parse_listen_address("localhost:0").first, "127.0.0.1");
  EXPECT_EQ(parse_listen_address("[::1]:9000"),
            std::make_pair(std::string("::1"), std::uint16_t{9000}));
  for (const char* bad :
       {"", "8080", ":8080", "host:", "host:80x", "host:65536", "[::1]8080", "host:123456"}) {
    EXPECT_THROW(parse_listen_address(bad), std::invalid_argument) << bad;
  }
}

}  // namespace
}  // namespace af::web

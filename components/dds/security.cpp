#include "security.hpp"

#include <fnmatch.h>
#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>

#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <memory>
#include <mutex>
#include <sstream>

#include <fastdds/dds/log/Log.hpp>
#include <fastdds/rtps/attributes/PropertyPolicy.h>

#include "runtime.hpp"

namespace quad::dds {

std::string default_security_dir() { return env_or_source_path("QUAD_SECURITY_DIR", "runs/security"); }

SecurityFiles security_files(const SecurityConfig& config) {
  std::string dir = config.dir.empty() ? default_security_dir() : config.dir;
  std::error_code ec;
  const std::filesystem::path abs = std::filesystem::absolute(dir, ec);
  if (!ec) dir = abs.lexically_normal().string();
  while (dir.size() > 1 && dir.back() == '/') dir.pop_back();
  const std::string id = dir + "/" + config.identity + "/";
  return {dir + "/identity_ca.pem", dir + "/permissions_ca.pem", dir + "/governance.smime",
          id + "cert.pem",          id + "key.pem",                id + "permissions.smime"};
}

namespace {
bool any_matches(const std::vector<std::string>& patterns, const std::string& topic) {
  for (const auto& p : patterns)
    if (fnmatch(p.c_str(), topic.c_str(), 0) == 0) return true;
  return false;
}
}  // namespace

bool SecurityGrant::may_publish(const std::string& topic) const { return any_matches(publish, topic); }
bool SecurityGrant::may_subscribe(const std::string& topic) const { return any_matches(subscribe, topic); }

namespace {

[[noreturn]] void fail(const std::string& file, const std::string& why) {
  throw RuntimeError("DDS-Security: " + file + ": " + why);
}

std::string openssl_error() {
  const unsigned long e = ERR_get_error();
  ERR_clear_error();
  if (e == 0) return "";
  char buf[256];
  ERR_error_string_n(e, buf, sizeof buf);
  return std::string(" (") + buf + ")";
}

struct BioFree { void operator()(BIO* b) const { BIO_free_all(b); } };
struct X509Free { void operator()(X509* x) const { X509_free(x); } };
struct KeyFree { void operator()(EVP_PKEY* k) const { EVP_PKEY_free(k); } };
struct StoreFree { void operator()(X509_STORE* s) const { X509_STORE_free(s); } };
struct CtxFree { void operator()(X509_STORE_CTX* c) const { X509_STORE_CTX_free(c); } };
struct P7Free { void operator()(PKCS7* p) const { PKCS7_free(p); } };
using Bio = std::unique_ptr<BIO, BioFree>;
using Cert = std::unique_ptr<X509, X509Free>;

std::string read_file(const std::string& path, const char* role) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    fail(path, std::string(role) + " not found (make the files with deploy/security/make_certs.sh)");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, std::string(role) + " cannot be read");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

Cert load_cert(const std::string& path, const char* role) {
  const std::string pem = read_file(path, role);
  Bio bio(BIO_new_mem_buf(pem.data(), static_cast<int>(pem.size())));
  Cert cert(PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr));
  if (!cert) fail(path, std::string(role) + " is not a PEM certificate" + openssl_error());
  return cert;
}

std::unique_ptr<X509_STORE, StoreFree> store_of(X509* ca) {
  std::unique_ptr<X509_STORE, StoreFree> store(X509_STORE_new());
  X509_STORE_add_cert(store.get(), ca);
  return store;
}

std::string rfc2253(X509_NAME* name) {
  Bio out(BIO_new(BIO_s_mem()));
  X509_NAME_print_ex(out.get(), name, 0, XN_FLAG_RFC2253);
  char* data = nullptr;
  const long n = BIO_get_mem_data(out.get(), &data);
  return std::string(data, static_cast<size_t>(n));
}

// The signed text of an S/MIME document, verified against `store` as Fast DDS does.
std::string verified_smime(const std::string& path, const char* role, X509_STORE* store, const std::string& ca_path) {
  const std::string text = read_file(path, role);
  Bio in(BIO_new_mem_buf(text.data(), static_cast<int>(text.size())));
  BIO* content_raw = nullptr;
  std::unique_ptr<PKCS7, P7Free> p7(SMIME_read_PKCS7(in.get(), &content_raw));
  Bio content(content_raw);
  if (!p7) fail(path, std::string(role) + " is not an S/MIME signed document" + openssl_error());
  Bio out(BIO_new(BIO_s_mem()));
  if (PKCS7_verify(p7.get(), nullptr, store, content.get(), out.get(), PKCS7_TEXT) != 1)
    fail(path, std::string(role) + ": the signature does not verify against the permissions CA '" + ca_path + "'" +
                   openssl_error());
  char* data = nullptr;
  const long n = BIO_get_mem_data(out.get(), &data);
  return std::string(data, static_cast<size_t>(n));
}

// Text of every <tag>...</tag> inside `xml`.
std::vector<std::string> elements(const std::string& xml, const std::string& tag) {
  std::vector<std::string> out;
  const std::string open = "<" + tag + ">", close = "</" + tag + ">";
  for (size_t at = xml.find(open); at != std::string::npos; at = xml.find(open, at)) {
    const size_t from = at + open.size(), to = xml.find(close, from);
    if (to == std::string::npos) break;
    out.push_back(xml.substr(from, to - from));
    at = to + close.size();
  }
  return out;
}

std::string trim(std::string s) {
  const auto b = s.find_first_not_of(" \t\r\n"), e = s.find_last_not_of(" \t\r\n");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

// Subject names compared as Fast DDS does in effect: the same attributes in the same order.
std::string without_spaces(const std::string& s) {
  std::string out;
  for (char c : s)
    if (c != ' ') out += c;
  return out;
}

// ISO 8601 UTC "YYYY-MM-DDTHH:MM:SS" -> seconds since the epoch; -1 when malformed.
long long iso_seconds(const std::string& iso) {
  std::tm tm{};
  std::istringstream in(trim(iso));
  in >> std::get_time(&tm, "%Y-%m-%dT%H:%M:%S");
  if (in.fail()) return -1;
  return static_cast<long long>(timegm(&tm));
}

std::vector<std::string> topics_of(const std::string& section) {
  std::vector<std::string> out;
  for (const auto& t : elements(section, "topic")) out.push_back(trim(t));
  return out;
}

}  // namespace

SecurityGrant check_security(const SecurityConfig& config) {
  if (config.identity.empty()) throw RuntimeError("DDS-Security: no identity (runtime.security.identity)");
  const SecurityFiles f = security_files(config);
  const Cert identity_ca = load_cert(f.identity_ca, "identity CA");
  const Cert permissions_ca = load_cert(f.permissions_ca, "permissions CA");
  const Cert cert = load_cert(f.certificate, "identity certificate");
  {
    const std::string pem = read_file(f.private_key, "private key");
    Bio bio(BIO_new_mem_buf(pem.data(), static_cast<int>(pem.size())));
    std::unique_ptr<EVP_PKEY, KeyFree> key(PEM_read_bio_PrivateKey(bio.get(), nullptr, nullptr, nullptr));
    if (!key) fail(f.private_key, "not a PEM private key" + openssl_error());
    if (X509_check_private_key(cert.get(), key.get()) != 1)
      fail(f.private_key, "does not match the identity certificate '" + f.certificate + "'");
  }
  {
    auto store = store_of(identity_ca.get());
    std::unique_ptr<X509_STORE_CTX, CtxFree> ctx(X509_STORE_CTX_new());
    X509_STORE_CTX_init(ctx.get(), store.get(), cert.get(), nullptr);
    if (X509_verify_cert(ctx.get()) != 1)
      fail(f.certificate, std::string("identity certificate rejected: ") +
                              X509_verify_cert_error_string(X509_STORE_CTX_get_error(ctx.get())) + " (identity CA '" +
                              f.identity_ca + "')");
  }
  auto permissions_store = store_of(permissions_ca.get());
  verified_smime(f.governance, "governance", permissions_store.get(), f.permissions_ca);
  const std::string permissions = verified_smime(f.permissions, "permissions", permissions_store.get(), f.permissions_ca);

  SecurityGrant grant;
  grant.subject = rfc2253(X509_get_subject_name(cert.get()));
  const long long now = static_cast<long long>(std::time(nullptr));
  std::vector<std::string> others;
  // <grant name="..."> carries an attribute: split on the opening tag by hand.
  for (size_t at = permissions.find("<grant"); at != std::string::npos; at = permissions.find("<grant", at + 1)) {
    const size_t end = permissions.find("</grant>", at);
    if (end == std::string::npos) break;
    const std::string g = permissions.substr(at, end - at);
    const auto subjects = elements(g, "subject_name");
    const std::string subject = subjects.empty() ? std::string() : trim(subjects.front());
    if (without_spaces(subject) != without_spaces(grant.subject)) {
      others.push_back(subject);
      continue;
    }
    const auto before = elements(g, "not_before"), after = elements(g, "not_after");
    const long long nb = before.empty() ? -1 : iso_seconds(before.front());
    const long long na = after.empty() ? -1 : iso_seconds(after.front());
    if (nb < 0 || na < 0) fail(f.permissions, "the grant for '" + subject + "' has no valid <validity> dates");
    if (now < nb) fail(f.permissions, "the grant for '" + subject + "' is not valid before " + trim(before.front()) + " UTC");
    if (now > na) fail(f.permissions, "the grant for '" + subject + "' expired on " + trim(after.front()) + " UTC");
    for (const auto& s : elements(g, "publish")) for (auto& t : topics_of(s)) grant.publish.push_back(t);
    for (const auto& s : elements(g, "subscribe")) for (auto& t : topics_of(s)) grant.subscribe.push_back(t);
    return grant;
  }
  std::string listed;
  for (const auto& o : others) listed += (listed.empty() ? "" : ", ") + ("'" + o + "'");
  fail(f.permissions, "no grant for the certificate's subject '" + grant.subject + "' (grants for: " +
                          (listed.empty() ? std::string("none") : listed) + ")");
}

void add_security_properties(const SecurityConfig& config, const std::string& participant_name,
                             eprosima::fastrtps::rtps::PropertyPolicy& properties) {
  const SecurityFiles f = security_files(config);
  auto& p = properties.properties();
  auto uri = [](const std::string& path) { return "file://" + path; };  // Fast DDS strips exactly "file://"
  p.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
  p.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_ca", uri(f.identity_ca));
  p.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_certificate", uri(f.certificate));
  p.emplace_back("dds.sec.auth.builtin.PKI-DH.private_key", uri(f.private_key));
  p.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
  p.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions_ca", uri(f.permissions_ca));
  p.emplace_back("dds.sec.access.builtin.Access-Permissions.governance", uri(f.governance));
  p.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions", uri(f.permissions));
  p.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
  if (!config.log_dir.empty()) {
    p.emplace_back("dds.sec.log.plugin", "builtin.DDS_LogTopic");
    p.emplace_back("dds.sec.log.builtin.DDS_LogTopic.logging_level", "NOTICE_LEVEL");
    p.emplace_back("dds.sec.log.builtin.DDS_LogTopic.log_file", config.log_dir + "/" + participant_name + ".security.log");
    p.emplace_back("dds.sec.log.builtin.DDS_LogTopic.distribute", "false");
  }
}

namespace {
std::mutex g_security_log_mutex;
std::string g_last_security_error;

class SecurityLogKeeper : public eprosima::fastdds::dds::LogConsumer {
 public:
  void Consume(const eprosima::fastdds::dds::Log::Entry& entry) override {
    if (entry.kind != eprosima::fastdds::dds::Log::Kind::Error || !entry.context.category) return;
    if (std::string(entry.context.category).find("SECURITY") == std::string::npos) return;
    std::lock_guard<std::mutex> lock(g_security_log_mutex);
    g_last_security_error = entry.message;
  }
};
}  // namespace

void watch_security_log() {
  static std::once_flag once;
  std::call_once(once, [] {
    eprosima::fastdds::dds::Log::RegisterConsumer(std::make_unique<SecurityLogKeeper>());
  });
}

std::string last_security_error() {
  eprosima::fastdds::dds::Log::Flush();
  std::lock_guard<std::mutex> lock(g_security_log_mutex);
  return g_last_security_error;
}

}  // namespace quad::dds

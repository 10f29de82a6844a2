#include "parallax/bag/bag.hpp"

#include <sqlite3.h>

#include "parallax/base/errors.hpp"

namespace parallax::bag {
namespace {

namespace fs = std::filesystem;

[[noreturn]] void fail(const fs::path& path, sqlite3* db, const std::string& what) {
  throw std::runtime_error(path.string() + ": " + what + (db ? std::string(": ") + sqlite3_errmsg(db) : ""));
}

const char* kSchema = R"sql(
CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, metadata TEXT NOT NULL);
CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
                    serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);
CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL,
                      data BLOB NOT NULL);
CREATE INDEX timestamp_idx ON messages (timestamp ASC);
CREATE TABLE parallax_recording(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE parallax_samples(message_id INTEGER PRIMARY KEY, source_timestamp INTEGER NOT NULL,
                              writer_guid BLOB NOT NULL);
)sql";

struct Statement {
  sqlite3_stmt* s = nullptr;
  ~Statement() { sqlite3_finalize(s); }
};

std::string column_text(sqlite3_stmt* s, int i) {
  const auto* t = sqlite3_column_text(s, i);
  return t ? reinterpret_cast<const char*>(t) : "";
}

std::vector<unsigned char> column_blob(sqlite3_stmt* s, int i) {
  const auto* b = static_cast<const unsigned char*>(sqlite3_column_blob(s, i));
  const int n = sqlite3_column_bytes(s, i);
  return b ? std::vector<unsigned char>(b, b + n) : std::vector<unsigned char>{};
}

}  // namespace

void CloseDb::operator()(sqlite3* db) const {
  sqlite3_close(db);
}

// ---- writer -------------------------------------------------------------------------------

Writer::Writer(const fs::path& path, const std::map<std::string, std::string>& info, const Options& options)
    : path_(path), options_(options) {
  std::error_code ec;
  if (fs::exists(path, ec)) throw ConfigError(path.string(), "exists (a recording is never overwritten)");
  sqlite3* db = nullptr;
  const int rc = sqlite3_open_v2(path.string().c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr);
  db_.reset(db);
  if (rc != SQLITE_OK) fail(path, db_.get(), "cannot create the recording");
  exec("PRAGMA journal_mode=WAL");
  exec("PRAGMA synchronous=NORMAL");
  exec("BEGIN");
  exec(kSchema);
  exec("INSERT INTO schema VALUES(3, 'humble')");
  Statement s;
  if (sqlite3_prepare_v2(db_.get(), "INSERT INTO parallax_recording VALUES(?, ?)", -1, &s.s, nullptr) != SQLITE_OK)
    fail(path_, db_.get(), "prepare");
  auto put = [&](const std::string& k, const std::string& v) {
    sqlite3_bind_text(s.s, 1, k.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(s.s, 2, v.c_str(), -1, SQLITE_TRANSIENT);
    if (sqlite3_step(s.s) != SQLITE_DONE) fail(path_, db_.get(), "write parallax_recording");
    sqlite3_reset(s.s);
  };
  put("format_version", std::to_string(kFormatVersion));
  for (const auto& [k, v] : info)
    if (k != "format_version") put(k, v);
  exec("COMMIT");
  if (sqlite3_prepare_v2(db_.get(), "INSERT INTO messages(topic_id, timestamp, data) VALUES(?, ?, ?)", -1,
                         &insert_message_, nullptr) != SQLITE_OK ||
      sqlite3_prepare_v2(db_.get(), "INSERT INTO parallax_samples VALUES(?, ?, ?)", -1, &insert_sample_, nullptr) !=
          SQLITE_OK)
    fail(path_, db_.get(), "prepare");
  last_commit_ = std::chrono::steady_clock::now();
}

Writer::~Writer() {
  try {
    flush();
  } catch (const std::exception&) {
  }
  sqlite3_finalize(insert_message_);
  sqlite3_finalize(insert_sample_);
}

void Writer::exec(const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_.get(), sql, nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string what = err ? err : "?";
    sqlite3_free(err);
    throw std::runtime_error(path_.string() + ": " + what);
  }
}

void Writer::begin_if_needed() {
  if (in_transaction_) return;
  exec("BEGIN");
  in_transaction_ = true;
}

std::int64_t Writer::add_topic(const TopicInfo& t) {
  Statement s;
  if (sqlite3_prepare_v2(
          db_.get(), "INSERT INTO topics(name, type, serialization_format, offered_qos_profiles) VALUES(?, ?, ?, ?)",
          -1, &s.s, nullptr) != SQLITE_OK)
    fail(path_, db_.get(), "prepare");
  sqlite3_bind_text(s.s, 1, t.name.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s.s, 2, t.type.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s.s, 3, t.serialization_format.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s.s, 4, t.offered_qos_profiles.c_str(), -1, SQLITE_TRANSIENT);
  if (sqlite3_step(s.s) != SQLITE_DONE) fail(path_, db_.get(), "add topic " + t.name);
  return sqlite3_last_insert_rowid(db_.get());
}

void Writer::write(const Message& m) {
  begin_if_needed();
  sqlite3_bind_int64(insert_message_, 1, m.topic_id);
  sqlite3_bind_int64(insert_message_, 2, m.timestamp_ns);
  // (an empty vector's data() may be null, which would bind NULL)
  if (m.data.empty())
    sqlite3_bind_zeroblob(insert_message_, 3, 0);
  else
    sqlite3_bind_blob(insert_message_, 3, m.data.data(), static_cast<int>(m.data.size()), SQLITE_STATIC);
  if (sqlite3_step(insert_message_) != SQLITE_DONE) fail(path_, db_.get(), "write a message");
  sqlite3_reset(insert_message_);
  sqlite3_bind_int64(insert_sample_, 1, sqlite3_last_insert_rowid(db_.get()));
  sqlite3_bind_int64(insert_sample_, 2, m.source_timestamp_ns);
  if (m.writer_guid.empty())
    sqlite3_bind_zeroblob(insert_sample_, 3, 0);
  else
    sqlite3_bind_blob(insert_sample_, 3, m.writer_guid.data(), static_cast<int>(m.writer_guid.size()), SQLITE_STATIC);
  if (sqlite3_step(insert_sample_) != SQLITE_DONE) fail(path_, db_.get(), "write a message");
  sqlite3_reset(insert_sample_);
  ++written_;
  ++pending_;
  if (pending_ >= options_.flush_every || std::chrono::steady_clock::now() - last_commit_ >= options_.flush_period)
    flush();
}

void Writer::flush() {
  if (in_transaction_) {
    exec("COMMIT");
    in_transaction_ = false;
  }
  pending_ = 0;
  last_commit_ = std::chrono::steady_clock::now();
}

// ---- reader -------------------------------------------------------------------------------

Reader::Reader(const fs::path& path) : path_(path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw ConfigError(path.string(), "recording missing (not a file)");
  // Read-only, but WAL needs the -shm file: a recording copied without it still opens.
  sqlite3* db = nullptr;
  const int rc = sqlite3_open_v2(path.string().c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  db_.reset(db);
  if (rc != SQLITE_OK) {
    const std::string why = db_ ? sqlite3_errmsg(db_.get()) : "?";
    throw ConfigError(path.string(), "cannot open as an SQLite file: " + why);
  }
  auto query = [&](const char* sql, const std::function<void(sqlite3_stmt*)>& row) {
    Statement s;
    if (sqlite3_prepare_v2(db_.get(), sql, -1, &s.s, nullptr) != SQLITE_OK)
      throw ConfigError(path_.string(), std::string("not a Parallax recording (") + sqlite3_errmsg(db_.get()) + ")");
    int rc;
    while ((rc = sqlite3_step(s.s)) == SQLITE_ROW) row(s.s);
    if (rc != SQLITE_DONE) throw ConfigError(path_.string(), std::string("unreadable: ") + sqlite3_errmsg(db_.get()));
  };
  int schema = -1;
  query("SELECT schema_version FROM schema", [&](sqlite3_stmt* s) { schema = sqlite3_column_int(s, 0); });
  if (schema != kRosbagSchemaVersion)
    throw ConfigError(path_.string(), "rosbag2 schema version " + std::to_string(schema) + " (this build reads " +
                                          std::to_string(kRosbagSchemaVersion) + ")");
  query("SELECT key, value FROM parallax_recording",
        [&](sqlite3_stmt* s) { info_[column_text(s, 0)] = column_text(s, 1); });
  const auto fv = info_.find("format_version");
  if (fv == info_.end()) throw ConfigError(path_.string(), "not a Parallax recording (no format_version)");
  int version = 0;
  try {
    version = std::stoi(fv->second);
  } catch (const std::exception&) {
    throw ConfigError(path_.string(), "format_version '" + fv->second + "' is not a number");
  }
  if (version > kFormatVersion)
    throw ConfigError(path_.string(), "recorded by a newer Parallax (format_version " + fv->second +
                                          "; this build reads up to " + std::to_string(kFormatVersion) + ")");
  query("SELECT id, name, type, serialization_format, offered_qos_profiles FROM topics ORDER BY id",
        [&](sqlite3_stmt* s) {
          topics_.push_back(
              {sqlite3_column_int64(s, 0), column_text(s, 1), column_text(s, 2), column_text(s, 3), column_text(s, 4)});
        });
  query("SELECT count(*) FROM messages JOIN parallax_samples ON messages.id = parallax_samples.message_id",
        [](sqlite3_stmt*) {});
}

Reader::~Reader() = default;

std::int64_t Reader::message_count() const {
  Statement s;
  if (sqlite3_prepare_v2(db_.get(), "SELECT count(*) FROM messages", -1, &s.s, nullptr) != SQLITE_OK)
    throw ConfigError(path_.string(), sqlite3_errmsg(db_.get()));
  return sqlite3_step(s.s) == SQLITE_ROW ? sqlite3_column_int64(s.s, 0) : 0;
}

void Reader::for_each(const std::function<bool(const Message&)>& fn) const {
  Statement s;
  if (sqlite3_prepare_v2(db_.get(),
                         "SELECT m.topic_id, m.timestamp, m.data, p.source_timestamp, p.writer_guid FROM messages m "
                         "LEFT JOIN parallax_samples p ON p.message_id = m.id ORDER BY m.timestamp, m.id",
                         -1, &s.s, nullptr) != SQLITE_OK)
    throw ConfigError(path_.string(), sqlite3_errmsg(db_.get()));
  int rc;
  Message m;
  while ((rc = sqlite3_step(s.s)) == SQLITE_ROW) {
    m.topic_id = sqlite3_column_int64(s.s, 0);
    m.timestamp_ns = sqlite3_column_int64(s.s, 1);
    m.data = column_blob(s.s, 2);
    m.source_timestamp_ns = sqlite3_column_int64(s.s, 3);
    m.writer_guid = column_blob(s.s, 4);
    if (!fn(m)) return;
  }
  if (rc != SQLITE_DONE) throw ConfigError(path_.string(), std::string("unreadable: ") + sqlite3_errmsg(db_.get()));
}

}  // namespace parallax::bag

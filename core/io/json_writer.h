// A small streaming JSON writer for reports (the command line's, the load test's): objects, arrays,
// strings (escaped), numbers (NaN and infinities as null), in insertion order.
//
//   JsonWriter json;
//   json.BeginObject();
//   json.Key("frames").Number(300);
//   json.EndObject();
//   std::string text = json.Take();   // {"frames": 300}
#ifndef MOCAP_CORE_IO_JSON_WRITER_H_
#define MOCAP_CORE_IO_JSON_WRITER_H_

#include <string>
#include <vector>

namespace mocap::io {

class JsonWriter final {
 public:
  JsonWriter& BeginObject();
  JsonWriter& EndObject();
  JsonWriter& BeginArray();
  JsonWriter& EndArray();
  JsonWriter& Key(const std::string& key);
  JsonWriter& String(const std::string& value);
  JsonWriter& Number(double value);
  JsonWriter& Bool(bool value);
  std::string Take() { return std::move(text_); }

 private:
  void Separate();
  std::string text_;
  std::vector<bool> first_;  // per open container: nothing written yet
  bool after_key_ = false;
};

}  // namespace mocap::io

#endif  // MOCAP_CORE_IO_JSON_WRITER_H_

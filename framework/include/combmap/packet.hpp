#pragma once
// The payload of a message between stages: an immutable value of a vocabulary type, shared (never
// copied) between all the stages that read it. Every type that travels on a port has a name
// (PortTypeName), which validation compares across plugins and `inspect` prints.

#include <memory>
#include <string_view>
#include <utility>

namespace combmap {

template <class T> struct PortTypeName;  // specialise with COMBMAP_PORT_TYPE

#define COMBMAP_PORT_TYPE(TYPE, NAME)                       \
  template <> struct combmap::PortTypeName<TYPE> {          \
    static constexpr std::string_view value = NAME;         \
  }

class Packet {
 public:
  Packet() = default;
  template <class T>
  static Packet Make(T value) {
    return Share<T>(std::make_shared<const T>(std::move(value)));
  }
  template <class T>
  static Packet Share(std::shared_ptr<const T> value) {
    Packet p;
    p.type_name_ = PortTypeName<T>::value;
    p.data_ = std::move(value);
    return p;
  }
  std::string_view type_name() const { return type_name_; }
  bool empty() const { return !data_; }

  // The value if it is a T, else nullptr.
  template <class T>
  const T* Get() const {
    return type_name_ == PortTypeName<T>::value ? static_cast<const T*>(data_.get()) : nullptr;
  }
  template <class T>
  std::shared_ptr<const T> GetShared() const {
    return type_name_ == PortTypeName<T>::value ? std::static_pointer_cast<const T>(data_) : nullptr;
  }

 private:
  std::string_view type_name_;
  std::shared_ptr<const void> data_;
};

}  // namespace combmap

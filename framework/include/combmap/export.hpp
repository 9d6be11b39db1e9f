#pragma once
// Plugins are built with hidden visibility; the framework's polymorphic classes and exceptions
// keep default visibility so that their vtables and type_info are one definition in
// libcombmap_framework that every plugin shares (dynamic_cast and catch work across .so files).
#define COMBMAP_API __attribute__((visibility("default")))

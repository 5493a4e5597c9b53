#pragma once
// One name table per enum: the words a user writes for each value (scene files, command lines,
// summaries). to_string, parsing, the command line's choices and the JSON reader all read the
// same table, so that a new value is spelt once.
//
//     inline constexpr config::NameTable<CameraType, 3> kCameraTypeNames{{
//         {CameraType::realistic, "realistic"}, ...}};
//     config::name_of(kCameraTypeNames, type)      -> "realistic"
//     config::from_name(kCameraTypeNames, "pinhole") -> CameraType::pinhole
//     config::names(kCameraTypeNames)              -> {"realistic", "thinlens", "pinhole"}

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace lensbake::config {

template <class E>
struct EnumName {
    E value;
    std::string_view name;
};

template <class E, std::size_t N>
using NameTable = std::array<EnumName<E>, N>;

// The value's name ("?" for a value the table lacks, which a complete table never does).
template <class E, std::size_t N>
constexpr std::string_view name_of(const NameTable<E, N>& table, E value) {
    for (const EnumName<E>& entry : table)
        if (entry.value == value) return entry.name;
    return "?";
}

template <class E, std::size_t N>
constexpr std::optional<E> from_name(const NameTable<E, N>& table, std::string_view name) {
    for (const EnumName<E>& entry : table)
        if (entry.name == name) return entry.value;
    return std::nullopt;
}

// Every name, in the table's order (CLI11's IsMember and JsonFields::choice take these).
template <class E, std::size_t N>
std::vector<std::string_view> names(const NameTable<E, N>& table) {
    std::vector<std::string_view> out;
    out.reserve(N);
    for (const EnumName<E>& entry : table) out.push_back(entry.name);
    return out;
}

// "a, b or c": the names for a message.
template <class E, std::size_t N>
std::string names_text(const NameTable<E, N>& table) {
    std::string out;
    for (std::size_t i = 0; i < N; ++i) {
        if (i > 0) out += (i + 1 == N) ? " or " : ", ";
        out += table[i].name;
    }
    return out;
}

}  // namespace lensbake::config

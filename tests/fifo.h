#pragma once
// Calling a reader on a FIFO so that a reader that does not refuse it fails the test instead of
// hanging it: the test holds the FIFO's other end open with a few bytes in it (opening it for
// reading and writing never blocks on Linux), so that such a reader opens it and reads them,
// then waits for more; after `patience` the test closes its end, which ends that read, and
// reports that the call did not return in time.

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <future>
#include <string>
#include <thread>

namespace lensbake::testing {

struct FifoCall {
    std::string result;    // what `call` returned
    bool in_time = false;  // it returned before the test closed its end
    bool made = false;     // the FIFO could be made and held
};

inline FifoCall call_on_fifo(const std::filesystem::path& fifo,
                             const std::function<std::string(const std::string&)>& call,
                             std::chrono::milliseconds patience = std::chrono::seconds(5)) {
    FifoCall out;
    std::error_code ec;
    std::filesystem::remove(fifo, ec);
    if (::mkfifo(fifo.c_str(), 0600) != 0) return out;
    const int held = ::open(fifo.c_str(), O_RDWR | O_NONBLOCK);
    if (held < 0) return out;
    out.made = ::write(held, "{}\n", 3) == 3;
    std::packaged_task<std::string()> task([&] { return call(fifo.string()); });
    std::future<std::string> result = task.get_future();
    std::thread thread(std::move(task));
    out.in_time = result.wait_for(patience) == std::future_status::ready;
    ::close(held);
    thread.join();
    out.result = result.get();
    return out;
}

}  // namespace lensbake::testing

// What survives crashes, full disks and corrupt input: files replaced atomically, logs that
// only grow by whole lines, write errors that name the file, the run-folder lock, archives
// whose lengths and values are checked before they are trusted, and bounded thread pools.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <hyperx/core/archive.hpp>
#include <hyperx/core/files.hpp>
#include <hyperx/core/running_mean_std.hpp>
#include <hyperx/core/thread_pool.hpp>
#include <hyperx/optim/adam.hpp>

#include "support/errors.hpp"
#include "support/reseal.hpp"
#include "support/scratch.hpp"

namespace hyperx {
namespace {

namespace fs = std::filesystem;

fs::path scratch(const std::string& name) { return test::scratch("hardening_" + name); }

std::string read(const fs::path& p) { return test::read_file(p); }

using test::error_of;

TEST(Files, AReplacedFileIsTheOldOrTheNewOneAndAFailureNamesIt) {
  const fs::path dir = scratch("atomic");
  const fs::path file = dir / "config.json";
  files::write_atomically(file, "old\n");
  files::write_atomically(file, "new\n");
  EXPECT_EQ(read(file), "new\n");
  EXPECT_FALSE(fs::exists(dir / "config.json.tmp"));
  // The temporary file cannot be created (a directory of its name): the old file stays, and
  // the error is an IoError naming the file.
  fs::create_directories(dir / "config.json.tmp" / "x");
  try {
    files::write_atomically(file, "newer\n");
    ADD_FAILURE() << "wrote through a directory";
  } catch (const IoError& e) {
    EXPECT_CONTAINS(e.what(), "config.json.tmp");
  }
  EXPECT_EQ(read(file), "new\n");
  // A directory that cannot exist (its parent is a file).
  EXPECT_CONTAINS(error_of([&] { files::create_directories(file / "run"); }),
                  "cannot create the directory '" + (file / "run").string() + "'");
  EXPECT_CONTAINS(error_of([&] { files::write_atomically(file / "x", "y"); }), "cannot write");
}

TEST(Files, ACopyIsWholeOrAbsentAndAFailureNamesTheFile) {
  const fs::path dir = scratch("copy");
  std::string big(3 * (1 << 20) + 17, '\0');  // three chunks and a piece
  for (std::size_t i = 0; i < big.size(); ++i) big[i] = char((i * 131 + i / 7) & 0xFF);
  files::write_atomically(dir / "agent.bin", big);
  files::copy_atomically(dir / "agent.bin", dir / "copy.bin");
  EXPECT_EQ(read(dir / "copy.bin"), big);
  files::write_atomically(dir / "empty.bin", "");
  files::copy_atomically(dir / "empty.bin", dir / "copy.bin");
  EXPECT_EQ(read(dir / "copy.bin"), "");
  EXPECT_CONTAINS(error_of([&] { files::copy_atomically(dir / "missing.bin", dir / "copy.bin"); }),
                  "cannot read '" + (dir / "missing.bin").string() + "'");
  EXPECT_EQ(read(dir / "copy.bin"), "");  // untouched
  EXPECT_CONTAINS(error_of([&] { files::copy_atomically(dir / "agent.bin", dir / "no" / "x"); }),
                  "cannot write");
  EXPECT_FALSE(fs::exists(dir / "no"));
}

TEST(Files, AStreamedFileIsWrittenAChunkAtATimeAndAFailedWriteKeepsItsError) {
  const fs::path dir = scratch("stream");
  const fs::path file = dir / "agent.bin";
  // Small writes that fill chunks, then one write larger than a chunk.
  std::string expected;
  const std::string big(std::size_t(5) << 19, 'b');  // 2.5 chunks
  files::stream_atomically(file, [&](std::ostream& out) {
    for (int i = 0; i < 200000; ++i) {
      const std::string piece = std::to_string(i) + ",";
      out << piece;
      expected += piece;
    }
    out.write(big.data(), std::streamsize(big.size()));
    expected += big;
    out << "end";
    expected += "end";
  });
  EXPECT_EQ(read(file), expected);
  EXPECT_FALSE(fs::exists(dir / "agent.bin.tmp"));
  // No chunk larger than the buffer, none empty, and every byte once, in order.
  std::vector<std::size_t> sizes;
  std::string sent;
  const auto put = [&](std::string_view bytes) {
    sizes.push_back(bytes.size());
    sent.append(bytes);
  };
  {
    files::PutStreambuf buffer(put);
    std::ostream out(&buffer);
    for (int i = 0; i < 300000; ++i) out << char('a' + i % 26);
    out.flush();
  }
  ASSERT_EQ(sent.size(), 300000u);
  EXPECT_EQ(sent[299999], char('a' + 299999 % 26));
  for (const std::size_t n : sizes) {
    EXPECT_GT(n, 0u);
    EXPECT_LE(n, files::PutStreambuf<decltype(put)>::kChunk);
  }
  // The writer fails half way (a full disk, or its own error): the old file stays, the
  // temporary file goes, and the error that comes out is the writer's, not a stream failure.
  const auto full = [](std::string_view) -> void {
    throw IoError("cannot write 'agent.bin.tmp': No space left on device");
  };
  {
    files::PutStreambuf buffer(full);
    std::ostream out(&buffer);
    out.exceptions(std::ios::badbit);
    EXPECT_CONTAINS(error_of([&] { out.write(big.data(), std::streamsize(big.size())); }),
                    "No space left on device");
  }
  EXPECT_CONTAINS(error_of([&] {
                    files::stream_atomically(file, [&](std::ostream& out) {
                      out.write(big.data(), std::streamsize(big.size()));
                      throw Error("the agent could not be serialised");
                    });
                  }),
                  "could not be serialised");
  EXPECT_EQ(read(file), expected);
  EXPECT_FALSE(fs::exists(dir / "agent.bin.tmp"));
  if (fs::exists("/dev/full")) {
    // stream_atomically writes to a temporary file beside its target, so a full disk is
    // simulated by the PutStreambuf above; /dev/full checks the same path through write(2).
    files::AppendFile dev("/dev/full");
    const auto to_dev = [&](std::string_view bytes) { dev.append(bytes); };
    files::PutStreambuf buffer(to_dev);
    std::ostream out(&buffer);
    out.exceptions(std::ios::badbit);
    EXPECT_CONTAINS(error_of([&] {
                      out << "x";
                      out.flush();
                    }),
                    "cannot write '/dev/full': No space left on device");
  }
}

TEST(Files, ALogKeepsOnlyWholeLinesAndAFullDiskIsAnError) {
  const fs::path dir = scratch("log");
  const fs::path log = dir / "metrics.csv";
  {
    std::ofstream(log) << "iteration,frames\n2,400\n4,800\n6,12";  // cut short by a crash
  }
  files::filter_lines(log, [](std::string_view line, std::size_t) { return line != "4,800"; });
  EXPECT_EQ(read(log), "iteration,frames\n2,400\n");
  files::AppendFile f(log);
  f.append("8,1600\n");
  f.sync();
  EXPECT_EQ(read(log), "iteration,frames\n2,400\n8,1600\n");
  // /dev/full fails every write with ENOSPC: the error names the file and the reason.
  if (fs::exists("/dev/full")) {
    files::AppendFile full("/dev/full");
    try {
      full.append("1,2\n");
      ADD_FAILURE() << "a write to /dev/full succeeded";
    } catch (const IoError& e) {
      EXPECT_CONTAINS(e.what(), "cannot write '/dev/full'");
      EXPECT_CONTAINS(e.what(), "No space left on device");
    }
  }
}

TEST(Files, ALockedDirectoryRefusesASecondHolderNamingTheFirst) {
  const fs::path dir = scratch("lock");
  {
    files::DirectoryLock first(dir);
    const std::string message = error_of([&] { files::DirectoryLock second(dir); });
    EXPECT_CONTAINS(message, "is in use by another process (PID " + std::to_string(::getpid()));
  }
  files::DirectoryLock again(dir);  // released with its holder
}

TEST(Archive, LengthsAreBoundedByTheFileBeforeAnythingIsAllocated) {
  std::ostringstream out(std::ios::binary);
  {
    ArchiveWriter ar(out);
    Matrix<double> m = Matrix<double>::Ones(3, 4);
    ar("m", m);
    ar.finish();
  }
  std::string bytes = out.str();
  // The rows field of entry "m": after the magic, the name's length and name, the type code.
  const std::size_t rows_at = sizeof detail::kArchiveMagic + 4 + 1 + 1;
  const std::uint64_t huge = std::uint64_t(1) << 40;
  std::memcpy(bytes.data() + rows_at, &huge, sizeof huge);
  const auto t0 = std::chrono::steady_clock::now();
  const std::string message = error_of([&] {
    std::istringstream in(bytes, std::ios::binary);
    ArchiveReader ar(in);
    Matrix<double> m;
    ar("m", m);
  });
  EXPECT_CONTAINS(message, "checkpoint entry 'm': 1099511627776x4 elements do not fit");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 0.5);
}

TEST(Archive, ASequenceOfZeroColumnsCannotSizeAnAllocation) {
  // rows x 0 elements take no bytes, so only the width can refuse a huge length for a string
  // or a vector, which is sized by its rows alone.
  const auto corrupt = [](const auto& value) {
    std::ostringstream out(std::ios::binary);
    {
      ArchiveWriter ar(out);
      ar("s", value);
      ar.finish();
    }
    std::string bytes = out.str();
    const std::size_t rows_at = sizeof detail::kArchiveMagic + 4 + 1 + 1;
    const std::uint64_t rows = (std::uint64_t(1) << 49) + 6, cols = 0;
    std::memcpy(bytes.data() + rows_at, &rows, sizeof rows);
    std::memcpy(bytes.data() + rows_at + sizeof rows, &cols, sizeof cols);
    return bytes;
  };
  const auto load = [](const std::string& bytes, auto value) {
    return error_of([&] {
      std::istringstream in(bytes, std::ios::binary);
      ArchiveReader ar(in);
      ar("s", value);
    });
  };
  const std::string expected =
      "checkpoint entry 's': a sequence of 562949953421318 elements in 0 columns, expected 1";
  EXPECT_CONTAINS(load(corrupt(std::string("run-name")), std::string()), expected);
  EXPECT_CONTAINS(load(corrupt(std::vector<float>{1, 2}), std::vector<float>()), expected);
}

TEST(Archive, FlagsTrailingBytesAndImpossibleStatisticsAreRejected) {
  RunningMeanStd rms(2);
  rms.update(Matrix<double>::Random(2, 5));
  bool flag = true;
  std::ostringstream out(std::ios::binary);
  {
    ArchiveWriter ar(out);
    ar("flag", flag);
    ar("rms", rms);
    ar.finish();
  }
  const std::string bytes = out.str();
  const auto load = [](const std::string& b) {
    return error_of([&] {
      std::istringstream in(b, std::ios::binary);
      ArchiveReader ar(in);
      bool f = false;
      RunningMeanStd r(2);
      ar("flag", f);
      ar("rms", r);
      ar.finish();
    });
  };
  EXPECT_EQ(load(bytes), "no error");
  EXPECT_CONTAINS(load(test::reseal(bytes, "flag", std::uint8_t(255))),
                  "'flag': a flag holds 255, expected 0 or 1");
  EXPECT_CONTAINS(load(bytes + '\0'), "bytes after the checksum");
  EXPECT_CONTAINS(load(bytes + bytes), "bytes after the checksum");
  for (const double var : {-1.0, double(INFINITY), std::nan("")}) {
    const double both[2] = {1.0, var};
    EXPECT_CONTAINS(load(test::reseal(bytes, "rms.var", both, sizeof both)), "RunningMeanStd")
        << var;
  }
  EXPECT_CONTAINS(load(test::reseal(bytes, "rms.count", -5.0)), "RunningMeanStd");
}

TEST(Archive, AnOptimizerWithAnImpossibleStepCountIsRejected) {
  optim::Adam<float> adam(3);
  Vector<float> x = Vector<float>::Ones(3), g = Vector<float>::Ones(3);
  adam.step(x, g);
  std::ostringstream out(std::ios::binary);
  {
    ArchiveWriter ar(out);
    ar("adam", adam);
    ar.finish();
  }
  const std::string bad = test::reseal(out.str(), "adam.t", (long long)(1) << 62);
  const std::string message = error_of([&] {
    std::istringstream in(bad, std::ios::binary);
    ArchiveReader ar(in);
    optim::Adam<float> b(3);
    ar("adam", b);
  });
  EXPECT_CONTAINS(message, "Adam: the checkpoint holds a step count of 4611686018427387904");
}

TEST(ThreadPool, AnImpossibleThreadCountIsAnErrorNotAHang) {
  EXPECT_CONTAINS(error_of([] { ThreadPool pool(100000); }),
                  "ThreadPool: threads must be in [1, 1024], got 100000");
  EXPECT_CONTAINS(error_of([] { ThreadPool pool(0); }), "got 0");
  // A failing loop body is rethrown, and the pool stays usable.
  ThreadPool pool(3);
  EXPECT_CONTAINS(error_of([&] {
                    pool.parallel_for(9, [](Index i) {
                      if (i == 4) throw Error("body 4 failed");
                    });
                  }),
                  "body 4 failed");
  int sum = 0;
  std::vector<int> parts(9, 0);
  pool.parallel_for(9, [&](Index i) { parts[std::size_t(i)] = int(i); });
  for (int v : parts) sum += v;
  EXPECT_EQ(sum, 36);
}

}  // namespace
}  // namespace hyperx

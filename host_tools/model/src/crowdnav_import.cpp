#include "dsarl/model/crowdnav_import.hpp"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <ctime>
#include <fstream>
#include <iterator>
#include <limits>
#include <memory>
#include <new>
#include <tuple>
#include <unordered_map>
#include <utility>
#include <vector>

#include <ATen/ATen.h>
#include <c10/util/Exception.h>
#include <caffe2/serialize/inline_container.h>
#include <caffe2/serialize/read_adapter_interface.h>
#include <nlohmann/json.hpp>

namespace dsarl::model {

namespace {

// libtorch 1.13's torch::pickle_load cannot read a state_dict: its unpickler
// turns collections.OrderedDict (what state_dict() returns) into None. So the
// zip container is read with libtorch's PyTorchStreamReader and data.pkl with
// the small pickle reader below, which knows dicts, tuples, lists, scalars,
// strings and torch's tensor/storage records, and refuses everything else.

// ---- pickle values ----------------------------------------------------------

enum class Kind : std::uint8_t {
  kNone,
  kBool,
  kInt,
  kFloat,
  kStr,
  kBytes,
  kTuple,
  kList,
  kDict,
  kGlobal,
  kStorage,
  kTensor
};

struct Obj;
using Ref = std::shared_ptr<Obj>;

struct StorageInfo {
  std::string type;  // "FloatStorage", ...
  std::string key;   // record data/<key>
  std::int64_t numel = 0;
};

struct Obj {
  Kind kind = Kind::kNone;
  bool b = false;
  std::int64_t i = 0;
  double f = 0.0;
  std::string s;                             // str, bytes, global ("module.name")
  std::vector<Ref> items;                    // tuple, list
  std::vector<std::pair<Ref, Ref>> entries;  // dict, in insertion order
  StorageInfo storage;                       // storage, tensor
  std::int64_t offset = 0;                   // tensor
  std::vector<std::int64_t> size, stride;    // tensor
};

Ref make(Kind k) {
  auto o = std::make_shared<Obj>();
  o->kind = k;
  return o;
}

const char* describe(Kind k) {
  switch (k) {
    case Kind::kNone: return "None";
    case Kind::kBool: return "a bool";
    case Kind::kInt: return "an int";
    case Kind::kFloat: return "a float";
    case Kind::kStr: return "a string";
    case Kind::kBytes: return "bytes";
    case Kind::kTuple: return "a tuple";
    case Kind::kList: return "a list";
    case Kind::kDict: return "a dict";
    case Kind::kGlobal: return "a Python class or function";
    case Kind::kStorage: return "a storage";
    case Kind::kTensor: return "a tensor";
  }
  return "?";
}

std::string hex_byte(unsigned v) {
  static const char* digits = "0123456789abcdef";
  std::string s = "0x";
  s += digits[(v >> 4) & 15u];
  s += digits[v & 15u];
  return s;
}

// ---- the pickle reader ----------------------------------------------------------

class Unpickler {
 public:
  Unpickler(const std::uint8_t* data, std::size_t size) : p_(data), n_(size) {}

  Ref load() {
    for (;;) {
      const std::size_t at = pos_;
      const unsigned op = byte();
      switch (op) {
        case 0x80: {  // PROTO
          const unsigned v = byte();
          if (v < 2 || v > 5) fail("pickle protocol " + std::to_string(v) + " is not supported");
          break;
        }
        case 0x95: skip(8); break;  // FRAME (length of the next frame; we read straight through)
        case '.': {                 // STOP
          if (stack_.size() != 1 || !marks_.empty()) fail("malformed pickle (stack not empty at STOP)");
          return stack_.back();
        }
        case '(': marks_.push_back(stack_.size()); break;  // MARK
        case ')': push(make(Kind::kTuple)); break;         // EMPTY_TUPLE
        case 't': {                                        // TUPLE
          Ref t = make(Kind::kTuple);
          t->items = pop_mark();
          push(t);
          break;
        }
        case 0x85:
        case 0x86:
        case 0x87: {  // TUPLE1..3
          const std::size_t k = op - 0x84u;
          if (stack_.size() < k) fail("malformed pickle (stack underflow)");
          Ref t = make(Kind::kTuple);
          t->items.assign(stack_.end() - static_cast<std::ptrdiff_t>(k), stack_.end());
          stack_.resize(stack_.size() - k);
          push(t);
          break;
        }
        case ']': push(make(Kind::kList)); break;  // EMPTY_LIST
        case 'l': {                                // LIST
          Ref l = make(Kind::kList);
          l->items = pop_mark();
          push(l);
          break;
        }
        case 'a': {  // APPEND
          Ref v = pop();
          Ref& l = top();
          if (l->kind != Kind::kList) fail("malformed pickle (APPEND to " + std::string(describe(l->kind)) + ")");
          l->items.push_back(v);
          break;
        }
        case 'e': {  // APPENDS
          std::vector<Ref> vs = pop_mark();
          Ref& l = top();
          if (l->kind != Kind::kList) fail("malformed pickle (APPENDS to " + std::string(describe(l->kind)) + ")");
          l->items.insert(l->items.end(), vs.begin(), vs.end());
          break;
        }
        case '}': push(make(Kind::kDict)); break;  // EMPTY_DICT
        case 'd': {                                // DICT
          std::vector<Ref> kv = pop_mark();
          Ref d = make(Kind::kDict);
          set_items(d, kv);
          push(d);
          break;
        }
        case 's': {  // SETITEM
          Ref v = pop();
          Ref k = pop();
          set_items(top(), {k, v});
          break;
        }
        case 'u': {  // SETITEMS
          std::vector<Ref> kv = pop_mark();
          set_items(top(), kv);
          break;
        }
        case 'N': push(make(Kind::kNone)); break;
        case 0x88:
        case 0x89: {  // NEWTRUE, NEWFALSE
          Ref b = make(Kind::kBool);
          b->b = op == 0x88;
          push(b);
          break;
        }
        case 'J': push_int(static_cast<std::int32_t>(static_cast<std::uint32_t>(le(4)))); break;  // BININT
        case 'K': push_int(static_cast<std::int64_t>(le(1))); break;                              // BININT1
        case 'M': push_int(static_cast<std::int64_t>(le(2))); break;                              // BININT2
        case 0x8a: push_long(le(1)); break;                                                       // LONG1
        case 0x8b: push_long(le(4)); break;                                                       // LONG4
        case 'G': {  // BINFLOAT (big-endian)
          std::uint64_t bits = 0;
          for (int k = 0; k < 8; ++k) bits = (bits << 8) | byte();
          Ref f = make(Kind::kFloat);
          std::memcpy(&f->f, &bits, sizeof bits);
          push(f);
          break;
        }
        case 'X': push_text(Kind::kStr, le(4)); break;     // BINUNICODE
        case 0x8c: push_text(Kind::kStr, le(1)); break;    // SHORT_BINUNICODE
        case 0x8d: push_text(Kind::kStr, le(8)); break;    // BINUNICODE8
        case 'T': push_text(Kind::kStr, le(4)); break;     // BINSTRING
        case 'U': push_text(Kind::kStr, le(1)); break;     // SHORT_BINSTRING
        case 'B': push_text(Kind::kBytes, le(4)); break;   // BINBYTES
        case 'C': push_text(Kind::kBytes, le(1)); break;   // SHORT_BINBYTES
        case 0x8e: push_text(Kind::kBytes, le(8)); break;  // BINBYTES8
        case 'c': {                                        // GLOBAL "module\nname\n"
          std::string module = line();
          std::string name = line();
          push_global(module, name);
          break;
        }
        case 0x93: {  // STACK_GLOBAL
          Ref name = pop();
          Ref module = pop();
          if (module->kind != Kind::kStr || name->kind != Kind::kStr)
            fail("malformed pickle (STACK_GLOBAL needs two strings)");
          push_global(module->s, name->s);
          break;
        }
        case 'q': memo_put(le(1)); break;          // BINPUT
        case 'r': memo_put(le(4)); break;          // LONG_BINPUT
        case 0x94: memo_put(memo_.size()); break;  // MEMOIZE
        case 'h': memo_get(le(1)); break;          // BINGET
        case 'j': memo_get(le(4)); break;          // LONG_BINGET
        case 'R': {                                // REDUCE
          Ref args = pop();
          Ref callable = pop();
          push(reduce(callable, args));
          break;
        }
        case 'b': {  // BUILD
          Ref state = pop();
          (void)state;
          // state_dict() sets `_metadata` (module versions) on its OrderedDict;
          // it does not matter for the tensors.
          if (top()->kind != Kind::kDict)
            fail("not a state_dict: the file holds a pickled object with state (" + std::string(describe(top()->kind)) +
                 ")");
          break;
        }
        case 'Q': {  // BINPERSID
          Ref pid = pop();
          push(persistent(pid));
          break;
        }
        case 0x81:
        case 0x92:
        case 'o':
        case 'i':  // NEWOBJ, NEWOBJ_EX, OBJ, INST
          fail(
              "not a state_dict: the file holds a pickled Python object (torch.save(model)?); CrowdNav saves "
              "model.state_dict(), save that instead");
        default: fail("unsupported pickle opcode " + hex_byte(op) + " at byte " + std::to_string(at) + " of data.pkl");
      }
    }
  }

 private:
  [[noreturn]] static void fail(const std::string& m) { throw ModelError(m); }

  unsigned byte() {
    if (pos_ >= n_) fail("data.pkl ends early (truncated or corrupt pickle)");
    return p_[pos_++];
  }
  void skip(std::size_t k) {
    if (n_ - pos_ < k) fail("data.pkl ends early (truncated or corrupt pickle)");
    pos_ += k;
  }
  std::uint64_t le(int bytes) {
    std::uint64_t v = 0;
    for (int k = 0; k < bytes; ++k) v |= static_cast<std::uint64_t>(byte()) << (8 * k);
    return v;
  }
  std::string line() {
    std::string s;
    for (;;) {
      const unsigned c = byte();
      if (c == '\n') return s;
      if (s.size() > 256) fail("malformed pickle (GLOBAL name too long)");
      s += static_cast<char>(c);
    }
  }

  void push(Ref r) {
    if (stack_.size() > 1000000) fail("malformed pickle (stack too deep)");
    stack_.push_back(std::move(r));
  }
  Ref pop() {
    if (stack_.empty() || (!marks_.empty() && stack_.size() <= marks_.back()))
      fail("malformed pickle (stack underflow)");
    Ref r = std::move(stack_.back());
    stack_.pop_back();
    return r;
  }
  Ref& top() {
    if (stack_.empty()) fail("malformed pickle (stack underflow)");
    return stack_.back();
  }
  std::vector<Ref> pop_mark() {
    if (marks_.empty()) fail("malformed pickle (no MARK)");
    const std::size_t m = marks_.back();
    marks_.pop_back();
    if (m > stack_.size()) fail("malformed pickle (MARK beyond the stack)");
    std::vector<Ref> items(stack_.begin() + static_cast<std::ptrdiff_t>(m), stack_.end());
    stack_.resize(m);
    return items;
  }

  void push_int(std::int64_t v) {
    Ref r = make(Kind::kInt);
    r->i = v;
    push(r);
  }
  void push_long(std::uint64_t nbytes) {  // two's complement, little-endian
    if (nbytes > 8) fail("integer too large in data.pkl");
    std::uint64_t v = 0;
    for (std::uint64_t k = 0; k < nbytes; ++k) v |= static_cast<std::uint64_t>(byte()) << (8 * k);
    if (nbytes > 0 && nbytes < 8 && (v >> (8 * nbytes - 1)) != 0)
      v |= ~std::uint64_t{0} << (8 * nbytes);  // sign-extend
    std::int64_t s = 0;
    std::memcpy(&s, &v, sizeof s);
    push_int(s);
  }
  void push_text(Kind k, std::uint64_t len) {
    if (len > n_ - pos_) fail("data.pkl ends early (truncated or corrupt pickle)");
    Ref r = make(k);
    r->s.assign(reinterpret_cast<const char*>(p_ + pos_), static_cast<std::size_t>(len));
    pos_ += static_cast<std::size_t>(len);
    push(r);
  }
  void push_global(const std::string& module, const std::string& name) {
    Ref g = make(Kind::kGlobal);
    g->s = module + "." + name;
    push(g);
  }

  void memo_put(std::uint64_t id) {
    if (memo_.size() > 10000000) fail("malformed pickle (memo too large)");
    memo_[id] = top();
  }
  void memo_get(std::uint64_t id) {
    auto it = memo_.find(id);
    if (it == memo_.end()) fail("malformed pickle (memo entry " + std::to_string(id) + " missing)");
    push(it->second);
  }

  static void set_items(const Ref& d, const std::vector<Ref>& kv) {
    if (d->kind != Kind::kDict) fail("malformed pickle (SETITEM on " + std::string(describe(d->kind)) + ")");
    if (kv.size() % 2 != 0) fail("malformed pickle (odd SETITEMS)");
    for (std::size_t k = 0; k < kv.size(); k += 2) d->entries.emplace_back(kv[k], kv[k + 1]);
  }

  static const std::vector<Ref>& tuple_items(const Ref& t, const char* what) {
    if (t->kind != Kind::kTuple)
      fail(std::string("malformed tensor record (") + what + " is " + describe(t->kind) + ")");
    return t->items;
  }
  static std::int64_t int_of(const Ref& v, const char* what) {
    if (v->kind != Kind::kInt) fail(std::string("malformed tensor record (") + what + " is " + describe(v->kind) + ")");
    return v->i;
  }

  static Ref reduce(const Ref& callable, const Ref& args) {
    if (callable->kind != Kind::kGlobal)
      fail("malformed pickle (REDUCE of " + std::string(describe(callable->kind)) + ")");
    const std::vector<Ref>& a = tuple_items(args, "the arguments");
    const std::string& name = callable->s;
    if (name == "collections.OrderedDict") {
      if (!a.empty()) fail("malformed pickle (OrderedDict with arguments)");
      return make(Kind::kDict);
    }
    if (name == "torch._utils._rebuild_tensor_v2" || name == "torch._utils._rebuild_tensor") {
      if (a.size() < 4) fail("malformed tensor record (" + std::to_string(a.size()) + " arguments)");
      if (a[0]->kind != Kind::kStorage) fail("malformed tensor record (no storage)");
      Ref t = make(Kind::kTensor);
      t->storage = a[0]->storage;
      t->offset = int_of(a[1], "the storage offset");
      for (const Ref& d : tuple_items(a[2], "the size")) t->size.push_back(int_of(d, "a size"));
      for (const Ref& d : tuple_items(a[3], "the stride")) t->stride.push_back(int_of(d, "a stride"));
      if (t->size.size() != t->stride.size()) fail("malformed tensor record (size and stride differ in length)");
      return t;
    }
    if (name == "torch._utils._rebuild_parameter" || name == "torch._utils._rebuild_parameter_with_state") {
      if (a.empty() || a[0]->kind != Kind::kTensor) fail("malformed parameter record");
      return a[0];
    }
    fail("not a state_dict: the file holds a pickled " + name +
         " (CrowdNav saves model.state_dict(); only dicts of tensors can be imported)");
  }

  static Ref persistent(const Ref& pid) {
    if (pid->kind != Kind::kTuple || pid->items.size() < 5 || pid->items[0]->kind != Kind::kStr ||
        pid->items[0]->s != "storage") {
      fail("malformed pickle (a persistent id that is not a tensor storage)");
    }
    const std::vector<Ref>& a = pid->items;
    if (a[1]->kind != Kind::kGlobal || a[2]->kind != Kind::kStr || a[4]->kind != Kind::kInt) {
      fail("malformed pickle (bad storage record)");
    }
    Ref s = make(Kind::kStorage);
    s->storage.type = a[1]->s;
    s->storage.key = a[2]->s;
    s->storage.numel = a[4]->i;
    if (s->storage.numel < 0) fail("malformed pickle (negative storage size)");
    return s;
  }

  const std::uint8_t* p_;
  std::size_t n_;
  std::size_t pos_ = 0;
  std::vector<Ref> stack_;
  std::vector<std::size_t> marks_;
  std::unordered_map<std::uint64_t, Ref> memo_;
};

// ---- the zip container ----------------------------------------------------------

// Reads from a buffer, never past its end (libtorch's MemoryReadAdapter does
// not check).
class BufferAdapter final : public caffe2::serialize::ReadAdapterInterface {
 public:
  explicit BufferAdapter(std::shared_ptr<const std::vector<char>> data) : d_(std::move(data)) {}
  size_t size() const override { return d_->size(); }
  size_t read(uint64_t pos, void* buf, size_t n, const char* /*what*/) const override {
    if (pos >= d_->size()) return 0;
    const size_t k = static_cast<size_t>(std::min<uint64_t>(n, d_->size() - pos));
    std::memcpy(buf, d_->data() + pos, k);
    return k;
  }

 private:
  std::shared_ptr<const std::vector<char>> d_;
};

std::string first_line(const std::string& s) {
  const std::size_t nl = s.find('\n');
  return nl == std::string::npos ? s : s.substr(0, nl);
}

std::string shape_str(const std::vector<std::int64_t>& s) {
  std::string out = "[";
  for (std::size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
  return out + "]";
}

struct DtypeInfo {
  at::ScalarType type;
  std::int64_t bytes;
};

bool storage_dtype(const std::string& storage_type, DtypeInfo& out) {
  if (storage_type == "torch.FloatStorage")
    out = {at::kFloat, 4};
  else if (storage_type == "torch.DoubleStorage")
    out = {at::kDouble, 8};
  else if (storage_type == "torch.HalfStorage")
    out = {at::kHalf, 2};
  else if (storage_type == "torch.BFloat16Storage")
    out = {at::kBFloat16, 2};
  else
    return false;
  return true;
}

std::string iso_now() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::tm tm{};
  gmtime_r(&t, &tm);
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

constexpr std::int64_t kMaxDim = 100000;                    // as the weights JSON reader allows
constexpr std::int64_t kMaxStride = std::int64_t{1} << 40;  // keeps offset + sum (size - 1) * stride in int64

// A state_dict's tensors: name -> Tensor. Tensors the architecture expects,
// with the expected shape, get their float32 data; others only their shape
// (validate() then names them as wrong-shape or extra).
std::map<std::string, Tensor> read_state_dict(const std::shared_ptr<const std::vector<char>>& bytes,
                                              const std::map<std::string, std::vector<int>>& expected) {
  caffe2::serialize::PyTorchStreamReader reader(std::make_shared<BufferAdapter>(bytes));
  if (!reader.hasRecord("data.pkl")) throw ModelError("not a torch.save file (the zip has no data.pkl)");
  if (reader.hasRecord("byteorder")) {
    auto [ptr, n] = reader.getRecord("byteorder");
    const std::string order(static_cast<const char*>(ptr.get()), n);
    if (order != "little") throw ModelError("byte order '" + order + "' is not supported (only little-endian)");
  }
  auto [pkl, pkl_size] = reader.getRecord("data.pkl");
  const Ref root = Unpickler(static_cast<const std::uint8_t*>(pkl.get()), pkl_size).load();
  if (root->kind != Kind::kDict) {
    throw ModelError(std::string("not a state_dict: the file holds ") + describe(root->kind) +
                     ", expected a dict of tensor names to tensors");
  }
  if (root->entries.empty()) throw ModelError("not a state_dict: the file holds an empty dict");

  std::map<std::string, std::tuple<at::DataPtr, std::size_t>> records;
  std::map<std::string, Tensor> out;
  std::size_t index = 0;
  for (const auto& [k, v] : root->entries) {
    if (k->kind != Kind::kStr) {
      throw ModelError("not a state_dict: key #" + std::to_string(index) + " is " + describe(k->kind) +
                       ", not a tensor name");
    }
    ++index;
    const std::string& name = k->s;
    const std::string where = "tensors." + name;
    if (out.count(name) != 0) throw ModelError(where + ": appears twice");
    if (v->kind != Kind::kTensor) {
      throw ModelError(where + ": is " + std::string(describe(v->kind)) +
                       ", not a tensor (is this a CrowdNav state_dict?)");
    }
    Tensor t;
    std::int64_t numel = 1;
    for (std::size_t d = 0; d < v->size.size(); ++d) {
      if (v->size[d] < 0 || v->size[d] > kMaxDim || v->stride[d] < 0 || v->stride[d] > kMaxStride) {
        throw ModelError(where + ": malformed tensor record (size " + shape_str(v->size) + ", stride " +
                         shape_str(v->stride) + ")");
      }
      t.shape.push_back(static_cast<int>(v->size[d]));
      numel *= v->size[d];
      if (numel > std::int64_t{1} << 31) throw ModelError(where + ": tensor too large (" + shape_str(v->size) + ")");
    }
    auto e = expected.find(name);
    if (e != expected.end() && e->second == t.shape) {
      DtypeInfo dt{};
      if (!storage_dtype(v->storage.type, dt)) {
        throw ModelError(where + ": holds " + v->storage.type + ", expected floating-point values");
      }
      const std::string record = "data/" + v->storage.key;
      auto r = records.find(v->storage.key);
      if (r == records.end()) {
        if (!reader.hasRecord(record))
          throw ModelError(where + ": its storage " + record + " is missing from the file");
        r = records.emplace(v->storage.key, reader.getRecord(record)).first;
      }
      const std::int64_t storage_numel = v->storage.numel;
      if (static_cast<std::uint64_t>(storage_numel) > std::get<1>(r->second) / static_cast<std::uint64_t>(dt.bytes)) {
        throw ModelError(where + ": its storage " + record + " holds " + std::to_string(std::get<1>(r->second)) +
                         " bytes, " + std::to_string(storage_numel) + " values need more (truncated file?)");
      }
      // The last element the tensor reads must lie inside the storage.
      if (v->size.size() > 8) {
        throw ModelError(where + ": malformed tensor record (" + std::to_string(v->size.size()) + " dimensions)");
      }
      if (v->offset < 0 || v->offset > kMaxStride) {
        throw ModelError(where + ": malformed tensor record (storage offset " + std::to_string(v->offset) + ")");
      }
      std::int64_t last = v->offset;
      for (std::size_t d = 0; d < v->size.size(); ++d) last += (v->size[d] - 1) * v->stride[d];
      if (numel > 0 && last >= storage_numel) {
        throw ModelError(where + ": malformed tensor record (reads past the end of its storage)");
      }
      if (numel > 0) {
        char* base = static_cast<char*>(std::get<0>(r->second).get()) + v->offset * dt.bytes;
        const at::Tensor src = at::from_blob(base, at::IntArrayRef(v->size), at::IntArrayRef(v->stride),
                                             at::TensorOptions().dtype(dt.type));
        const at::Tensor f = src.to(at::kFloat).contiguous();
        const float* fp = f.data_ptr<float>();
        t.data.assign(fp, fp + numel);
      }
    }
    out.emplace(name, std::move(t));
  }
  return out;
}

}  // namespace

Model import_crowdnav_sarl(const std::string& pth_path, bool with_om) {
  const char* kind = with_om ? "om-sarl" : "sarl";
  Model m;
  m.arch = default_architecture(PolicyKind::kSarl, with_om);
  m.arch.with_global_state = true;  // CrowdNav policy.config [sarl] with_global_state = true
  m.actions.speed_samples = 5;      // CrowdNav: 5 speeds x 16 headings + the zero action = 81
  m.actions.rotation_samples = 16;
  m.actions.include_stop = true;
  m.lookahead = LookaheadMode::kOracle;  // CrowdNav's query_env = true
  m.gamma = 0.9;
  m.env = sim::WorldConfig{};  // CrowdNav's env.config defaults
  const auto expected = expected_tensors(m.arch);

  auto bytes = std::make_shared<std::vector<char>>();
  try {
    std::ifstream in(pth_path, std::ios::binary);
    if (!in) throw ModelError("cannot open the CrowdNav model file");
    bytes->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    if (in.bad()) throw ModelError("read error");
    const std::vector<char>& b = *bytes;
    if (b.size() < 4) throw ModelError("not a torch.save file (" + std::to_string(b.size()) + " bytes)");
    if (!(b[0] == 'P' && b[1] == 'K' && b[2] == 3 && b[3] == 4)) {
      if (static_cast<unsigned char>(b[0]) == 0x80) {
        throw ModelError(
            "legacy torch.save format (PyTorch < 1.6 or _use_new_zipfile_serialization=False); re-save it with "
            "a newer PyTorch: torch.save(torch.load(OLD), NEW)");
      }
      throw ModelError("not a torch.save file (no zip header)");
    }
    m.tensors = read_state_dict(bytes, expected);
    try {
      validate(m);
    } catch (const ModelError& e) {
      // Say so when the input width is the other variant's.
      auto it = m.tensors.find("mlp1.0.weight");
      const int other = kJointDim + (with_om ? 0 : m.arch.local_map.size());
      if (it != m.tensors.end() && it->second.shape.size() == 2 && it->second.shape[1] == other) {
        throw ModelError(std::string(e.what()) + " (input width " + std::to_string(other) + " is " +
                         (with_om ? "plain SARL: use --policy sarl" : "OM-SARL: use --policy om-sarl") + ")");
      }
      throw;
    }
  } catch (const ModelError& e) {
    throw ModelError(pth_path + ": " + e.what());
  } catch (const c10::Error& e) {
    throw ModelError(pth_path + ": not a readable torch.save zip file (" + first_line(e.what_without_backtrace()) +
                     ")");
  } catch (const std::bad_alloc&) {
    throw ModelError(pth_path + ": corrupt file (a record claims more memory than is available)");
  } catch (const std::exception& e) {
    throw ModelError(pth_path + ": cannot read it as a torch.save file (" + first_line(e.what()) + ")");
  }

  m.provenance.source = "imported-crowdnav";
  m.provenance.trainer_version = "dsarl " DSARL_VERSION " import-crowdnav";
  m.provenance.seed = 0;
  m.provenance.created = iso_now();
  m.provenance.notes = nlohmann::json{{"imported_from", pth_path},
                                      {"file_bytes", bytes->size()},
                                      {"crowdnav_policy", kind},
                                      {"crowdnav_network",
                                       "crowd_nav/policy/sarl.py ValueNetwork, policy.config [sarl] defaults "
                                       "(mlp1 150,100; mlp2 100,50; attention 100,100,1; mlp3 150,100,100,1; "
                                       "with_global_state)"},
                                      {"softmax",
                                       "CrowdNav: exp(a)*(a != 0)/sum, no max subtraction; dsarl subtracts the max "
                                       "(identical for non-zero scores)"}}
                           .dump();
  return m;
}

}  // namespace dsarl::model

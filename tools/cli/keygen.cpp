#include "keygen.h"

#include <filesystem>
#include <iostream>

#include "paonav/common/curve_keys.h"

namespace paonav::cli {

int runKeygen(const KeygenOptions& o) {
  if (o.role.empty() != o.allowList.empty()) {
    std::cerr << "paonav keygen: --role and --allow-list go together\n";
    return 2;
  }
  std::error_code ec;
  const bool created = std::filesystem::create_directories(o.dir, ec);
  if (ec) {
    std::cerr << "paonav keygen: cannot create " << o.dir << ": " << ec.message() << "\n";
    return 1;
  }
  // Programs refuse key files in a directory group or others may write
  // (they could replace a pinned key): a new one is made safe whatever the umask.
  if (created)
    std::filesystem::permissions(o.dir, std::filesystem::perms::group_write | std::filesystem::perms::others_write,
                                 std::filesystem::perm_options::remove, ec);
  auto w = writeKeyPair(o.dir, o.name, o.force);
  if (!w.ok()) {
    std::cerr << "paonav keygen: " << w.error().message << "\n";
    return 1;
  }
  std::cout << "secret key  " << w->secretFile.string() << "  (mode 0600: only its program's user may read it)\n"
            << "public key  " << w->publicFile.string() << "  " << w->pair.keys.publicKey << "\n";
  if (!o.allowList.empty()) {
    AllowedKey k{o.name, parseKeyRole(o.role).valueOr(KeyRole::kWatch), w->pair.keys.publicKey};
    if (auto st = appendAllowList(o.allowList, k); !st.ok()) {
      std::cerr << "paonav keygen: " << st.error().message << "\n";
      return 1;
    }
    std::cout << "allowed     " << o.name << " as " << o.role << " in " << o.allowList << "\n";
  }
  return 0;
}

int runAllow(const AllowOptions& o) {
  auto pub = readPublicKeyFile(o.publicKeyFile);
  if (!pub.ok()) {
    std::cerr << "paonav allow: " << pub.error().message << "\n";
    return 1;
  }
  auto role = parseKeyRole(o.role);
  if (!role.ok()) {
    std::cerr << "paonav allow: " << role.error().message << "\n";
    return 2;
  }
  AllowedKey k{pub->id, *role, pub->publicKey};
  if (auto st = appendAllowList(o.allowList, k); !st.ok()) {
    std::cerr << "paonav allow: " << st.error().message << "\n";
    return 1;
  }
  std::cout << "allowed " << k.id << " as " << o.role << " in " << o.allowList << "\n";
  return 0;
}

}  // namespace paonav::cli

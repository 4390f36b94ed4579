/**
 * A few emptied containers per thread, kept with their capacity for the next user.
 *
 * Registrations and estimators built inside a loop allocate the same large arrays
 * (covariances, correspondence slots) for every cloud. Freed all together, they go
 * back to the operating system, and each new object then pays a page fault per 4 KiB
 * page, which on a virtual machine costs more than filling the array
 * (docs/BENCHMARKS.md, "Fresh objects and memory
 * reuse"). A container handed to keep() stays allocated
 * on this thread; take() hands it out again.
 */
#pragma once

#include <algorithm>
#include <cstddef>
#include <memory>
#include <utility>
#include <vector>

namespace pcl_wgicp
{
namespace common
{

/** \brief At most kSlots spare containers of type Container per thread. Container
 * needs capacity() (0: nothing worth keeping) and clear() (keeps the storage). */
template <typename Container, std::size_t Slots = 4> class SpareBuffers
{
public:
  static constexpr std::size_t kSlots = Slots;

  /** \brief Keep a container's storage (it is cleared); when all slots are full the
   * smallest container, this one included, is freed. */
  static void keep(Container&& c)
  {
    if (c.capacity() == 0 || storeGone())
      return;
    c.clear();
    auto& s = slots();
    if (s.size() < kSlots) {
      s.push_back(std::move(c));
      return;
    }
    auto smallest = std::min_element(s.begin(), s.end(), byCapacity);
    if (smallest->capacity() < c.capacity())
      *smallest = std::move(c);
  }

  /** \brief An empty container: the smallest kept one with room for n elements, else
   * the largest kept one, else a new one. */
  static Container take(std::size_t n)
  {
    if (storeGone())
      return Container();
    auto& s = slots();
    if (s.empty())
      return Container();
    auto best = s.end();
    for (auto it = s.begin(); it != s.end(); ++it)
      if (it->capacity() >= n && (best == s.end() || it->capacity() < best->capacity()))
        best = it;
    if (best == s.end())
      best = std::max_element(s.begin(), s.end(), byCapacity);
    Container out = std::move(*best);
    s.erase(best);
    return out;
  }

  /** \brief A shared container that comes back to this store (of the thread that
   * releases it last) instead of being freed. */
  static std::shared_ptr<Container> makeShared(std::size_t n)
  {
    return std::shared_ptr<Container>(new Container(take(n)), [](Container* c) {
      keep(std::move(*c));
      delete c;
    });
  }

private:
  static bool byCapacity(const Container& a, const Container& b)
  {
    return a.capacity() < b.capacity();
  }

  // Containers released while the thread (or the program) ends, after the store was
  // destroyed, are simply freed: the flag is trivially destructible and outlives it.
  static bool& storeGone()
  {
    thread_local bool gone = false;
    return gone;
  }

  struct Store {
    std::vector<Container> slots;
    ~Store()
    {
      storeGone() = true;
    }
  };

  static std::vector<Container>& slots()
  {
    thread_local Store store;
    return store.slots;
  }
};

} // namespace common
} // namespace pcl_wgicp

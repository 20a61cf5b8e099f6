#pragma once
// bullet_pair_reserve: Bullet's allocator stocked, before the first step, with the blocks
// that a world's collision pairs take when they form.
//   (pairs) => bullet_heap::reserve for every size class a forming pair asks for
// Why: when the boxes of two vehicles (or a vehicle and an avatar) start to overlap,
// Bullet allocates inside the step: a compound-compound algorithm's child-pair cache
// (btHashedSimplePairCache, 88 B) and its pair, hash and next arrays, which double as the
// rings' segments meet (8 B to 512 B). The blocks go back on bullet_heap's free lists when
// the pair ends, so a world stops allocating once it has seen its largest set of pairs;
// without a reservation that takes the first seconds of a crowded run (measured: 2511
// allocations in seconds 2–4 of `phui stress -n 1000`). Bullet's shared arrays (the pair
// cache, the solver's constraint pools, the island arrays) also double now and then as the
// pair and contact counts reach new highs: 2 KiB to 256 KiB blocks.
// The footprint is measured, not derived (Bullet 3.24, the World's 37-child vehicle
// compound): in `phui stress` runs of 6–60 s with 1–1000 vehicles, 0–50 avatars and
// several seeds, each size class's peak of live blocks after setup. The table has 1–2
// blocks per pair in each class a pair asks for (the measured growth was at most 0.93 per
// vehicle in any class), an eighth of a block per pair (at least 4) of the 2 KiB and 4 KiB
// classes, and 1–4 blocks of each larger class up to pairs × 2 KiB. With them each of 15
// such runs (1, 4, 10, 20, 40, 64, 100, 300, 1000 vehicles) stepped without a single
// malloc (`phui stress` prints the count). Cost, as heap per vehicle in `phui stress`
// without avatars: 47.2 KiB at 1000 vehicles, 54.8 at 100, 61.1 at 20, 72.9 at 10, against
// 40.5 / 41.1 / – / 46 without (a world reserves at least ~120 KiB). A world that forms
// more pairs than reserved takes the rest from malloc, as without the reservation.
// Thread-safety: as bullet_heap::reserve (any thread).

namespace phui {

// Stocks Bullet's allocator for `pairs` simultaneous vehicle–vehicle or vehicle–avatar
// pairs (tops up: blocks already free count). pairs <= 0 reserves nothing.
void reserve_bullet_pairs(int pairs);

}  // namespace phui

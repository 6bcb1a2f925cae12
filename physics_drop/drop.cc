#include "physics_drop/drop.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>

#include <BulletCollision/CollisionShapes/btConvexPolyhedron.h>
#include <LinearMath/btConvexHullComputer.h>
#include <btBulletCollisionCommon.h>
#include <btBulletDynamicsCommon.h>
#include <fmt/format.h>
#include <Eigen/Eigenvalues>

#include "core/error.h"
#include "core/log.h"
#include "physics_drop/convex_decomposition.h"

namespace cad2skill::physics_drop {
namespace {

btVector3 ToBt(const Eigen::Vector3d& v) {
  return btVector3(static_cast<btScalar>(v.x()), static_cast<btScalar>(v.y()),
                   static_cast<btScalar>(v.z()));
}

Eigen::Vector3d FromBt(const btVector3& v) { return {v.x(), v.y(), v.z()}; }

btTransform ToBt(const Pose& pose) {
  const Eigen::Matrix3d r = pose.linear();
  btMatrix3x3 basis(static_cast<btScalar>(r(0, 0)), static_cast<btScalar>(r(0, 1)),
                    static_cast<btScalar>(r(0, 2)), static_cast<btScalar>(r(1, 0)),
                    static_cast<btScalar>(r(1, 1)), static_cast<btScalar>(r(1, 2)),
                    static_cast<btScalar>(r(2, 0)), static_cast<btScalar>(r(2, 1)),
                    static_cast<btScalar>(r(2, 2)));
  return btTransform(basis, ToBt(Eigen::Vector3d(pose.translation())));
}

Pose FromBt(const btTransform& t) {
  Pose pose = Pose::Identity();
  const btMatrix3x3& b = t.getBasis();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) pose.linear()(r, c) = b[r][c];
  pose.translation() = FromBt(t.getOrigin());
  return pose;
}

// Convex hull of points, shrunk by `shrink` along its face normals, as a vertex list.
std::vector<Eigen::Vector3d> ShrunkHull(const std::vector<Eigen::Vector3d>& points, double shrink) {
  std::vector<double> coords;
  coords.reserve(points.size() * 3);
  for (const auto& p : points) coords.insert(coords.end(), {p.x(), p.y(), p.z()});
  btConvexHullComputer hull;
  hull.compute(coords.data(), 3 * sizeof(double), static_cast<int>(points.size()),
               static_cast<btScalar>(shrink), static_cast<btScalar>(0.25));
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < hull.vertices.size(); ++i) out.push_back(FromBt(hull.vertices[i]));
  if (out.size() < 4) {
    // Shrinking collapsed a thin part; fall back to the unshrunk hull.
    hull.compute(coords.data(), 3 * sizeof(double), static_cast<int>(points.size()), 0, 0);
    out.clear();
    for (int i = 0; i < hull.vertices.size(); ++i) out.push_back(FromBt(hull.vertices[i]));
  }
  return out;
}

// Keeps at most `n` vertices by farthest-point sampling (deterministic: ties break by index).
std::vector<Eigen::Vector3d> Simplify(const std::vector<Eigen::Vector3d>& v, int n) {
  if (static_cast<int>(v.size()) <= n) return v;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : v) centroid += p;
  centroid /= static_cast<double>(v.size());
  std::vector<double> dist(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) dist[i] = (v[i] - centroid).squaredNorm();
  std::vector<Eigen::Vector3d> out;
  for (int k = 0; k < n; ++k) {
    const auto best =
        static_cast<std::size_t>(std::max_element(dist.begin(), dist.end()) - dist.begin());
    out.push_back(v[best]);
    for (std::size_t i = 0; i < v.size(); ++i) {
      dist[i] = std::min(dist[i], (v[i] - v[best]).squaredNorm());
    }
  }
  return out;
}

std::unique_ptr<btConvexHullShape> MakeHullShape(const std::vector<Eigen::Vector3d>& vertices,
                                                 double margin) {
  auto shape = std::make_unique<btConvexHullShape>();
  for (const auto& p : vertices) shape->addPoint(ToBt(p), false);
  shape->recalcLocalAabb();
  shape->setMargin(static_cast<btScalar>(margin));
  shape->initializePolyhedralFeatures();
  return shape;
}

// Mesh of the convex hull of points (for mass properties of open meshes).
Mesh HullMesh(const std::vector<Eigen::Vector3d>& points) {
  std::vector<double> coords;
  for (const auto& p : points) coords.insert(coords.end(), {p.x(), p.y(), p.z()});
  btConvexHullComputer hull;
  hull.compute(coords.data(), 3 * sizeof(double), static_cast<int>(points.size()), 0, 0);
  Mesh m;
  for (int i = 0; i < hull.vertices.size(); ++i) {
    m.positions.push_back(FromBt(hull.vertices[i]).cast<float>());
  }
  for (int f = 0; f < hull.faces.size(); ++f) {
    const btConvexHullComputer::Edge* first = &hull.edges[hull.faces[f]];
    const int a = first->getSourceVertex();
    const btConvexHullComputer::Edge* e = first->getNextEdgeOfFace();
    int b = e->getSourceVertex();
    e = e->getNextEdgeOfFace();
    while (e->getSourceVertex() != a) {
      const int c = e->getSourceVertex();
      m.triangles.emplace_back(a, b, c);
      b = c;
      e = e->getNextEdgeOfFace();
    }
  }
  return m;
}

struct ObjectShape {
  std::unique_ptr<btCollisionShape> shape;
  std::vector<std::unique_ptr<btCollisionShape>> parts;
  Pose body_from_object = Pose::Identity();  // body frame: centre of mass, principal axes
  btVector3 inertia{0, 0, 0};
  CollisionInfo info;
};

class PenetrationCallback : public btCollisionWorld::ContactResultCallback {
 public:
  btScalar addSingleResult(btManifoldPoint& cp, const btCollisionObjectWrapper*, int, int,
                           const btCollisionObjectWrapper*, int, int) override {
    if (cp.getDistance() < 0) hit = true;
    return 0;
  }
  bool hit = false;
};

}  // namespace

DropConfig ReadDropConfig(ConfigNode& root) {
  DropConfig c;
  auto n = root.Map("drop");
  n.Read("step_hz", &c.step_hz, Range{30, 100000, false});
  n.Read("solver_iterations", &c.solver_iterations, Range::Closed(1, 1000));
  n.Read("min_time_s", &c.min_time_s, Range::NonNegative());
  n.Read("max_time_s", &c.max_time_s, Range::Positive());
  if (c.max_time_s < c.min_time_s) {
    n.Fail("max_time_s", fmt::format("{} is below min_time_s ({})", c.max_time_s, c.min_time_s));
  }
  n.Read("rest_window_s", &c.rest_window_s, Range::Positive());
  n.Read("rest_samples", &c.rest_samples, Range::Closed(1, 1000));
  n.Read("rest_position_m", &c.rest_position_m, Range::Positive());
  n.Read("rest_rotation_rad", &c.rest_rotation_rad, Range::Positive());
  n.Read("mass_kg", &c.mass_kg, Range::Positive());
  n.Read("friction", &c.friction, Range::NonNegative());
  n.Read("linear_damping", &c.linear_damping, Range::Closed(0, 1));
  n.Read("angular_damping", &c.angular_damping, Range::Closed(0, 1));
  n.Read("margin_m", &c.margin_m, Range{0, 0.05, true});
  n.Read("sleep_linear_mps", &c.sleep_linear_mps, Range::NonNegative());
  n.Read("sleep_angular_radps", &c.sleep_angular_radps, Range::NonNegative());
  n.Read("sleep_at_rest", &c.sleep_at_rest);
  std::vector<double> lo(c.spawn_min.data(), c.spawn_min.data() + 3);
  std::vector<double> hi(c.spawn_max.data(), c.spawn_max.data() + 3);
  n.Read("spawn_min", &lo, 3, Range::Any());
  n.Read("spawn_max", &hi, 3, Range::Any());
  c.spawn_min = Eigen::Vector3d(lo[0], lo[1], lo[2]);
  c.spawn_max = Eigen::Vector3d(hi[0], hi[1], hi[2]);
  if (!(c.spawn_min.array() <= c.spawn_max.array()).all()) {
    n.Fail("spawn_max", "must be at least spawn_min in every coordinate");
  }
  n.Read("max_spawn_tries", &c.max_spawn_tries, Range::Closed(1, 100000));
  n.Read("max_hull_vertices", &c.max_hull_vertices, Range::Closed(4, 10000));
  n.Read("concavity_threshold", &c.concavity_threshold, Range::Closed(0, 1));
  n.Finish();
  return c;
}

std::vector<int> SampleInstances(const std::vector<scene::ObjectSpec>& objects, Rng& rng) {
  std::vector<int> out;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const int n = static_cast<int>(std::lround(objects[i].instances.Sample(rng)));
    for (int k = 0; k < n; ++k) out.push_back(static_cast<int>(i));
  }
  return out;
}

struct Dropper::Impl {
  DropConfig config;
  scene::RoomSpec room;
  std::vector<ObjectShape> shapes;
  std::vector<std::string> names;
  std::unique_ptr<btBoxShape> floor_shape, wall_x_shape, wall_y_shape;
};

Dropper::Dropper(const std::vector<scene::LoadedObject>& objects, const scene::RoomSpec& room,
                 const DropConfig& config)
    : impl_(std::make_unique<Impl>()) {
  impl_->config = config;
  impl_->room = room;
  const double margin = config.margin_m;
  for (const auto& object : objects) {
    ObjectShape os;
    const Mesh& mesh = object.mesh;
    std::vector<Eigen::Vector3d> points;
    points.reserve(mesh.positions.size());
    for (const auto& p : mesh.positions) points.push_back(p.cast<double>());

    // Mass properties from the mesh when it is closed, else from its convex hull.
    const Mesh hull_mesh = HullMesh(points);
    const double hull_volume = std::abs(SignedVolume(hull_mesh));
    const bool closed = object.report.boundary_edges == 0;
    MassProperties mp = ComputeMassProperties(closed ? mesh : hull_mesh, config.mass_kg);
    if (!(mp.volume > 1e-12)) {
      mp = ComputeMassProperties(hull_mesh, config.mass_kg);
      if (!(mp.volume > 1e-12)) {
        throw Error(fmt::format("object '{}' ({}): mesh has no volume (flat or degenerate)",
                                object.spec.name, object.spec.mesh.string()));
      }
    }
    os.info.volume_ratio = hull_volume > 0 ? mp.volume / hull_volume : 1.0;

    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(mp.inertia_about_com);
    Eigen::Matrix3d axes = eig.eigenvectors();
    if (axes.determinant() < 0) axes.col(2) = -axes.col(2);
    Pose object_from_body = Pose::Identity();
    object_from_body.linear() = axes;
    object_from_body.translation() = mp.center_of_mass;
    os.body_from_object = object_from_body.inverse();
    const Eigen::Vector3d principal = eig.eigenvalues().cwiseMax(1e-12);
    os.inertia = ToBt(principal);

    std::vector<Eigen::Vector3d> points_in_body;
    points_in_body.reserve(points.size());
    for (const auto& p : points) points_in_body.push_back(os.body_from_object * p);

    bool decompose = object.spec.collision == scene::CollisionMode::kDecomposition;
    if (object.spec.collision == scene::CollisionMode::kAuto) {
      decompose = closed && os.info.volume_ratio < config.concavity_threshold;
    }
    if (decompose) {
      Mesh in_body = mesh;
      for (auto& p : in_body.positions) p = (os.body_from_object * p.cast<double>()).cast<float>();
      const auto pieces = DecomposeConvex(in_body);
      auto compound = std::make_unique<btCompoundShape>();
      for (const auto& piece : pieces) {
        auto hull = Simplify(ShrunkHull(piece, margin), config.max_hull_vertices);
        auto part = MakeHullShape(hull, margin);
        compound->addChildShape(btTransform::getIdentity(), part.get());
        os.info.vertices += static_cast<int>(hull.size());
        os.parts.push_back(std::move(part));
      }
      os.info.decomposed = true;
      os.info.parts = static_cast<int>(pieces.size());
      os.shape = std::move(compound);
    } else {
      auto hull = Simplify(ShrunkHull(points_in_body, margin), config.max_hull_vertices);
      os.info.vertices = static_cast<int>(hull.size());
      os.shape = MakeHullShape(hull, margin);
    }
    log::Debug("object '{}': collision {} ({} part(s), {} vertices), volume/hull {:.3f}",
               object.spec.name, os.info.decomposed ? "decomposition" : "hull", os.info.parts,
               os.info.vertices, os.info.volume_ratio);
    impl_->names.push_back(object.spec.name);
    impl_->shapes.push_back(std::move(os));
  }
  const double h = room.half_extent_m, wall_h = room.wall_height_m, t = 0.5;
  impl_->floor_shape = std::make_unique<btBoxShape>(ToBt(Eigen::Vector3d(h + t, h + t, t)));
  impl_->wall_x_shape = std::make_unique<btBoxShape>(ToBt(Eigen::Vector3d(t, h + t, wall_h / 2)));
  impl_->wall_y_shape = std::make_unique<btBoxShape>(ToBt(Eigen::Vector3d(h + t, t, wall_h / 2)));
  for (auto* s : {impl_->floor_shape.get(), impl_->wall_x_shape.get(), impl_->wall_y_shape.get()}) {
    s->setMargin(static_cast<btScalar>(margin));
  }
}

Dropper::~Dropper() = default;

const CollisionInfo& Dropper::collision_info(int object) const {
  return impl_->shapes.at(static_cast<std::size_t>(object)).info;
}

// One simulation: a fresh Bullet world with the room, so that a result depends only on what is
// put into it.
class Dropper::World {
 public:
  World(const Dropper::Impl& impl)
      : impl_(impl),
        dispatcher_(&collision_config_),
        world_(&dispatcher_, &broadphase_, &solver_, &collision_config_) {
    const DropConfig& cfg = impl.config;
    world_.setGravity(btVector3(0, 0, -9.81f));
    world_.getSolverInfo().m_numIterations = cfg.solver_iterations;
    world_.getSolverInfo().m_splitImpulse = 1;
    const double h = impl.room.half_extent_m, wall_h = impl.room.wall_height_m, t = 0.5;
    AddStatic(impl.floor_shape.get(), {0, 0, -t});
    AddStatic(impl.wall_x_shape.get(), {h + t, 0, wall_h / 2});
    AddStatic(impl.wall_x_shape.get(), {-h - t, 0, wall_h / 2});
    AddStatic(impl.wall_y_shape.get(), {0, h + t, wall_h / 2});
    AddStatic(impl.wall_y_shape.get(), {0, -h - t, wall_h / 2});
  }
  ~World() {
    for (auto& b : bodies_) world_.removeRigidBody(b.get());
    for (auto& b : statics_) world_.removeRigidBody(b.get());
  }

  std::unique_ptr<btRigidBody> MakeBody(int object) const {
    const DropConfig& cfg = impl_.config;
    if (object < 0 || object >= static_cast<int>(impl_.shapes.size())) {
      throw Error(fmt::format("drop: object index {} out of range ({} objects)", object,
                              impl_.shapes.size()));
    }
    const ObjectShape& os = impl_.shapes[static_cast<std::size_t>(object)];
    btRigidBody::btRigidBodyConstructionInfo info(static_cast<btScalar>(cfg.mass_kg), nullptr,
                                                  os.shape.get(), os.inertia);
    info.m_friction = static_cast<btScalar>(cfg.friction);
    info.m_linearDamping = static_cast<btScalar>(cfg.linear_damping);
    info.m_angularDamping = static_cast<btScalar>(cfg.angular_damping);
    info.m_linearSleepingThreshold = static_cast<btScalar>(cfg.sleep_linear_mps);
    info.m_angularSleepingThreshold = static_cast<btScalar>(cfg.sleep_angular_radps);
    return std::make_unique<btRigidBody>(info);
  }

  // True when `body` at its current transform penetrates anything in the world.
  bool Collides(btRigidBody& body) {
    PenetrationCallback hit;
    world_.contactTest(&body, hit);
    return hit.hit;
  }

  void Add(std::unique_ptr<btRigidBody> body, int object) {
    world_.addRigidBody(body.get());
    bodies_.push_back(std::move(body));
    objects_.push_back(object);
  }

  // A static collider with the object's shape.
  void AddFixed(int object, const Pose& world_from_object) {
    const ObjectShape& os = impl_.shapes.at(static_cast<std::size_t>(object));
    btRigidBody::btRigidBodyConstructionInfo info(0, nullptr, os.shape.get());
    info.m_startWorldTransform = ToBt(world_from_object * os.body_from_object.inverse());
    info.m_friction = static_cast<btScalar>(impl_.config.friction);
    auto body = std::make_unique<btRigidBody>(info);
    world_.addRigidBody(body.get());
    statics_.push_back(std::move(body));
  }

  // Steps `frames` times `frame_dt`; the poses of the dynamic bodies after each frame.
  std::vector<std::vector<Pose>> Frames(int frames, double frame_dt) {
    const DropConfig& cfg = impl_.config;
    const btScalar dt = static_cast<btScalar>(1.0 / cfg.step_hz);
    const long long steps = std::max(1LL, std::llround(frame_dt * cfg.step_hz));
    std::vector<std::vector<Pose>> out;
    for (int f = 0; f < frames; ++f) {
      for (long long s = 0; s < steps; ++s) world_.stepSimulation(dt, 0, dt);
      std::vector<Pose> poses;
      for (std::size_t i = 0; i < bodies_.size(); ++i) {
        const ObjectShape& os = impl_.shapes[static_cast<std::size_t>(objects_[i])];
        poses.push_back(FromBt(bodies_[i]->getWorldTransform()) * os.body_from_object);
      }
      out.push_back(std::move(poses));
    }
    return out;
  }

  // Steps until every body is at rest (after min_time_s) or max_time_s has passed.
  DropResult Run(DropResult result) {
    const DropConfig& cfg = impl_.config;
    const btScalar dt = static_cast<btScalar>(1.0 / cfg.step_hz);
    const long long window_steps = std::max(1LL, std::llround(cfg.rest_window_s * cfg.step_hz));
    const long long sample_steps = std::max(1LL, window_steps / cfg.rest_samples);
    const std::size_t samples = static_cast<std::size_t>(window_steps / sample_steps);
    const long long min_steps = std::llround(cfg.min_time_s * cfg.step_hz);
    const long long max_steps = std::max(1LL, std::llround(cfg.max_time_s * cfg.step_hz));
    // history[i]: body i's poses at the last `samples` + 1 sample steps, oldest first.
    std::vector<std::deque<btTransform>> history(bodies_.size());
    for (std::size_t i = 0; i < bodies_.size(); ++i)
      history[i].push_back(bodies_[i]->getWorldTransform());
    std::vector<bool> still(bodies_.size(), false);
    long long step = 0;
    bool all_still = bodies_.empty();
    while (step < max_steps) {
      world_.stepSimulation(dt, 0, dt);
      ++step;
      if (step % sample_steps != 0) continue;
      all_still = true;
      bool all_asleep = true;
      for (std::size_t i = 0; i < bodies_.size(); ++i) {
        btRigidBody& body = *bodies_[i];
        const btTransform now = body.getWorldTransform();
        auto& h = history[i];
        h.push_back(now);
        if (h.size() > samples + 1) h.pop_front();
        double moved = 0, turned = 0;
        for (const btTransform& then : h) {
          moved = std::max(moved, double((now.getOrigin() - then.getOrigin()).length()));
          const btQuaternion dq = now.getRotation() * then.getRotation().inverse();
          turned = std::max(turned, 2.0 * std::acos(std::min(1.0, std::abs(double(dq.getW())))));
        }
        const bool asleep = cfg.sleep_at_rest && body.getActivationState() == ISLAND_SLEEPING;
        still[i] = asleep || (h.size() == samples + 1 && moved <= cfg.rest_position_m &&
                              turned <= cfg.rest_rotation_rad);
        if (still[i] && !asleep && cfg.sleep_at_rest && body.getActivationState() == ACTIVE_TAG) {
          // Bullet sends the island to sleep once all of its bodies want to; a body faster
          // than the sleep speeds turns itself active again.
          body.setActivationState(WANTS_DEACTIVATION);
        }
        if (!still[i] && step + sample_steps > max_steps) {
          log::Debug(
              "drop: '{}' still moving after {:.1f} s: {:.2f} mm and {:.3f} rad in the "
              "last {:.2f} s, at z = {:.3f} m, {}",
              impl_.names[static_cast<std::size_t>(objects_[i])],
              static_cast<double>(step) / cfg.step_hz, 1000 * moved, turned, cfg.rest_window_s,
              now.getOrigin().z(), body.isActive() ? "awake" : "asleep");
        }
        all_still = all_still && still[i];
        all_asleep = all_asleep && asleep;
      }
      if ((all_still || all_asleep) && step >= min_steps) break;
    }
    result.diagnostics.simulated_time_s = static_cast<double>(step) / cfg.step_hz;
    result.diagnostics.all_at_rest = all_still;

    // Deepest penetration between any two shapes after settling.
    world_.performDiscreteCollisionDetection();
    double deepest = 0;
    for (int m = 0; m < dispatcher_.getNumManifolds(); ++m) {
      const btPersistentManifold* manifold = dispatcher_.getManifoldByIndexInternal(m);
      for (int c = 0; c < manifold->getNumContacts(); ++c) {
        deepest =
            std::max(deepest, -static_cast<double>(manifold->getContactPoint(c).getDistance()));
      }
    }
    result.diagnostics.max_penetration_m = deepest;

    const double h = impl_.room.half_extent_m;
    for (std::size_t i = 0; i < bodies_.size(); ++i) {
      scene::PlacedInstance inst;
      inst.object = objects_[i];
      const ObjectShape& os = impl_.shapes[static_cast<std::size_t>(inst.object)];
      inst.world_from_object = FromBt(bodies_[i]->getWorldTransform()) * os.body_from_object;
      inst.at_rest = still[i];
      const Eigen::Vector3d p = inst.world_from_object.translation();
      inst.left_room = std::abs(p.x()) > h || std::abs(p.y()) > h || p.z() < -0.01 ||
                       p.z() > impl_.room.wall_height_m;
      if (inst.left_room) result.diagnostics.left_room.push_back(static_cast<int>(i));
      result.instances.push_back(inst);
    }
    return result;
  }

 private:
  void AddStatic(btCollisionShape* shape, const Eigen::Vector3d& at) {
    btRigidBody::btRigidBodyConstructionInfo info(0, nullptr, shape);
    info.m_startWorldTransform = btTransform(btQuaternion::getIdentity(), ToBt(at));
    info.m_friction = static_cast<btScalar>(impl_.config.friction);
    auto body = std::make_unique<btRigidBody>(info);
    world_.addRigidBody(body.get());
    statics_.push_back(std::move(body));
  }

  const Dropper::Impl& impl_;
  btDefaultCollisionConfiguration collision_config_;
  btCollisionDispatcher dispatcher_;
  btDbvtBroadphase broadphase_;
  btSequentialImpulseConstraintSolver solver_;
  btDiscreteDynamicsWorld world_;
  std::vector<std::unique_ptr<btRigidBody>> statics_;
  std::vector<std::unique_ptr<btRigidBody>> bodies_;
  std::vector<int> objects_;
};

DropResult Dropper::Drop(const std::vector<int>& object_of_instance, Rng& rng) const {
  const DropConfig& cfg = impl_->config;
  World world(*impl_);
  DropResult result;
  for (int object : object_of_instance) {
    auto body = world.MakeBody(object);
    const ObjectShape& os = impl_->shapes[static_cast<std::size_t>(object)];
    bool placed = false;
    for (int attempt = 0; attempt < cfg.max_spawn_tries && !placed; ++attempt) {
      ++result.diagnostics.spawn_tries;
      Pose world_from_object = Pose::Identity();
      world_from_object.linear() = rng.UniformRotation().toRotationMatrix();
      for (int k = 0; k < 3; ++k) {
        world_from_object.translation()[k] = rng.Uniform(cfg.spawn_min[k], cfg.spawn_max[k]);
      }
      body->setWorldTransform(ToBt(world_from_object * os.body_from_object.inverse()));
      placed = !world.Collides(*body);
    }
    if (!placed) {
      ++result.diagnostics.not_placed;
      log::Warn(
          "drop: no collision-free spawn pose for an instance of '{}' after {} tries; "
          "skipped",
          impl_->names[static_cast<std::size_t>(object)], cfg.max_spawn_tries);
      continue;
    }
    world.Add(std::move(body), object);
  }
  return world.Run(std::move(result));
}

DropResult Dropper::Settle(const std::vector<scene::PlacedInstance>& released) const {
  World world(*impl_);
  for (const auto& r : released) {
    auto body = world.MakeBody(r.object);
    const ObjectShape& os = impl_->shapes[static_cast<std::size_t>(r.object)];
    body->setWorldTransform(ToBt(r.world_from_object * os.body_from_object.inverse()));
    world.Add(std::move(body), r.object);
  }
  return world.Run(DropResult{});
}

std::vector<std::vector<Pose>> Dropper::Simulate(const std::vector<scene::PlacedInstance>& bodies,
                                                 const std::vector<bool>& fixed, int frames,
                                                 double frame_dt) const {
  if (fixed.size() != bodies.size())
    throw Error(fmt::format("simulate: {} fixed flags for {} bodies", fixed.size(), bodies.size()));
  World world(*impl_);
  std::vector<int> dynamic;
  for (std::size_t i = 0; i < bodies.size(); ++i) {
    if (fixed[i]) {
      world.AddFixed(bodies[i].object, bodies[i].world_from_object);
      continue;
    }
    auto body = world.MakeBody(bodies[i].object);
    const ObjectShape& os = impl_->shapes[static_cast<std::size_t>(bodies[i].object)];
    body->setWorldTransform(ToBt(bodies[i].world_from_object * os.body_from_object.inverse()));
    world.Add(std::move(body), bodies[i].object);
    dynamic.push_back(static_cast<int>(i));
  }
  const auto moving = world.Frames(frames, frame_dt);
  std::vector<std::vector<Pose>> out;
  for (const auto& m : moving) {
    std::vector<Pose> all;
    for (const auto& b : bodies) all.push_back(b.world_from_object);
    for (std::size_t k = 0; k < dynamic.size(); ++k)
      all[static_cast<std::size_t>(dynamic[k])] = m[k];
    out.push_back(std::move(all));
  }
  return out;
}

}  // namespace cad2skill::physics_drop

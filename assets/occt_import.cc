#include "assets/occt_import.h"

#include <fmt/format.h>
#include <BRepMesh_IncrementalMesh.hxx>
#include <BRep_Tool.hxx>
#include <IFSelect_ReturnStatus.hxx>
#include <IGESControl_Reader.hxx>
#include <Interface_Static.hxx>
#include <Message.hxx>
#include <Message_Messenger.hxx>
#include <Message_PrinterOStream.hxx>
#include <Poly_Triangulation.hxx>
#include <STEPControl_Reader.hxx>
#include <Standard_Failure.hxx>
#include <TopExp_Explorer.hxx>
#include <TopoDS.hxx>
#include <TopoDS_Face.hxx>
#include <TopoDS_Shape.hxx>

#include "core/error.h"

namespace cad2skill::assets {
namespace {

template <typename Reader>
TopoDS_Shape ReadShape(Reader& reader, const std::filesystem::path& file, const char* name) {
  const IFSelect_ReturnStatus status = reader.ReadFile(file.c_str());
  if (status != IFSelect_RetDone) {
    throw Error(fmt::format("{}: OpenCASCADE could not read the {} file (status {})", file.string(),
                            name, static_cast<int>(status)));
  }
  if (reader.TransferRoots() == 0) {
    throw Error(
        fmt::format("{}: no shapes could be transferred from the {} file", file.string(), name));
  }
  return reader.OneShape();
}

}  // namespace

Mesh TessellateCad(const std::filesystem::path& file, CadFormat format, double linear_deflection_mm,
                   double angular_deflection_rad, std::size_t* faces) {
  TopoDS_Shape shape;
  // OpenCASCADE prints transfer statistics to stdout; cad2skill reports through its own log.
  Message::DefaultMessenger()->RemovePrinters(STANDARD_TYPE(Message_PrinterOStream));
  try {
    Interface_Static::SetCVal("xstep.cascade.unit", "MM");
    if (format == CadFormat::kStep) {
      STEPControl_Reader reader;
      shape = ReadShape(reader, file, "STEP");
    } else {
      IGESControl_Reader reader;
      shape = ReadShape(reader, file, "IGES");
    }
    BRepMesh_IncrementalMesh mesher(shape, linear_deflection_mm, false, angular_deflection_rad,
                                    false);
    if (!mesher.IsDone()) {
      throw Error(fmt::format("{}: OpenCASCADE tessellation failed", file.string()));
    }
  } catch (const Standard_Failure& e) {
    throw Error(fmt::format("{}: OpenCASCADE: {}", file.string(), e.GetMessageString()));
  }

  Mesh mesh;
  *faces = 0;
  for (TopExp_Explorer ex(shape, TopAbs_FACE); ex.More(); ex.Next()) {
    const TopoDS_Face& face = TopoDS::Face(ex.Current());
    TopLoc_Location location;
    const Handle(Poly_Triangulation) tri = BRep_Tool::Triangulation(face, location);
    if (tri.IsNull()) continue;
    ++*faces;
    const gp_Trsf transform = location.Transformation();
    const int offset = static_cast<int>(mesh.positions.size());
    for (int i = 1; i <= tri->NbNodes(); ++i) {
      const gp_Pnt p = tri->Node(i).Transformed(transform);
      mesh.positions.emplace_back(static_cast<float>(p.X()), static_cast<float>(p.Y()),
                                  static_cast<float>(p.Z()));
    }
    const bool reversed = face.Orientation() == TopAbs_REVERSED;
    for (int i = 1; i <= tri->NbTriangles(); ++i) {
      int a, b, c;
      tri->Triangle(i).Get(a, b, c);
      if (reversed) std::swap(b, c);
      mesh.triangles.emplace_back(offset + a - 1, offset + b - 1, offset + c - 1);
    }
  }
  ComputeVertexNormals(mesh);
  return mesh;
}

}  // namespace cad2skill::assets

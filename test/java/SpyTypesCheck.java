// lcm-spy's type discovery finds every frontel type: lcm.spy.LCMTypeDatabase
// (which scans the class path with lcm.util.ClassDiscoverer) must map each
// class's LCM_FINGERPRINT back to that class, for every .lcm file we ship.
//
//   java -cp lcm.jar:TYPES.jar:. SpyTypesCheck TYPES.jar LCMTYPES_DIR...
import java.io.File;
import java.util.ArrayList;
import java.util.Enumeration;
import java.util.List;
import java.util.jar.JarEntry;
import java.util.jar.JarFile;

public class SpyTypesCheck {
  public static void main(String[] args) throws Exception {
    if (args.length < 2) {
      System.err.println("usage: SpyTypesCheck TYPES.jar LCMTYPES_DIR...");
      System.exit(2);
    }
    List<String> classes = new ArrayList<>();
    try (JarFile jar = new JarFile(args[0])) {
      for (Enumeration<JarEntry> e = jar.entries(); e.hasMoreElements();) {
        String name = e.nextElement().getName();
        if (name.endsWith(".class") && !name.contains("$")) {
          classes.add(name.substring(0, name.length() - 6).replace('/', '.'));
        }
      }
    }
    int lcmFiles = 0;
    for (int i = 1; i < args.length; ++i) {
      File[] files = new File(args[i]).listFiles((dir, n) -> n.endsWith(".lcm"));
      lcmFiles += files == null ? 0 : files.length;
    }

    lcm.spy.LCMTypeDatabase db = new lcm.spy.LCMTypeDatabase();
    int passed = 0, failed = 0;
    for (String name : classes) {
      Class<?> cls = Class.forName(name);
      long fingerprint = cls.getField("LCM_FINGERPRINT").getLong(null);
      Class<?> found = db.getClassByFingerprint(fingerprint);
      if (found == cls) {
        ++passed;
      } else {
        ++failed;
        System.out.println("FAIL: lcm-spy does not find " + name + " (found " + found + ")");
      }
    }
    if (classes.size() != lcmFiles) {
      ++failed;
      System.out.println("FAIL: the jar has " + classes.size() + " types but the sources have " + lcmFiles + " .lcm files");
    } else {
      ++passed;
    }
    System.out.println(passed + " passed, " + failed + " failed");
    System.exit(failed == 0 ? 0 : 1);
  }
}
